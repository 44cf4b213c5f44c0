# Ours on speaker-listener (issue 16, X12): the one-hot preset (maddpg_onehot: openai/maddpg's
# hyperparameters, one-hot Gumbel actions, argmax evaluation) with 5-step TD targets (n_steps:
# the listener's last approach reaches the critic within one target) and positive signalling on
# the speaker's words (signalling: the code forms on every seed). Run:
#   python -m marine_rl.train +scenario=mpe_speaker_listener scenario.listener_action=mpe \
#     +algo=maddpg_comm +experiment=maddpg_reference experiment.num_envs=40 \
#     algo.updates_per_batch=10
# (the X12 runs: +algo=maddpg_onehot algo.n_steps=5 algo.signalling=1.0, the same config)
defaults:
  - maddpg_onehot
  - _self_
n_steps: 5
signalling: 1.0
