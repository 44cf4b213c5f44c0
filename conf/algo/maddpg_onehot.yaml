# One-hot MADDPG on speaker-listener: the reference preset (maddpg_reference: openai/maddpg's
# hyperparameters) with one-hot actions. Each Gumbel head hands the env, the buffer and the
# critic the argmax one-hot of its sample, differentiated straight-through (gumbel_hard), and
# acts with the argmax one-hot of its logits when deterministic (gumbel_eval: softmax, the mode).
# With openai's soft samples the speaker's words stay a blur and the listener parks at the
# landmarks' centroid (docs/training.md, "Speaker-listener"); maddpg_comm adds n-step targets
# and signalling. Run:
#   python -m marine_rl.train +scenario=mpe_speaker_listener scenario.listener_action=mpe \
#     +algo=maddpg_onehot +experiment=maddpg_reference
defaults:
  - maddpg_reference
  - _self_
gumbel_hard: true
gumbel_eval: softmax
