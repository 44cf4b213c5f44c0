# Ours on speaker-listener (issue 16, X12): the one-hot preset (maddpg_onehot: openai/maddpg's
# hyperparameters, one-hot Gumbel actions, argmax evaluation) with 5-step TD targets (n_steps:
# the listener's last approach reaches the critic within one target), positive signalling on
# the speaker's words (signalling: the code forms on every seed) and a 200k-transition buffer
# (buffer_size: with openai's 1e6 the first episodes' far-off listeners, returns near -40 against
# -8 later, stay in the buffer for 1M frames and swamp the critic's resolution near the goal;
# every 1e6 run's value loss fell 10-30x, and its reach rose, when they left it). Run:
#   python -m marine_rl.train +scenario=mpe_speaker_listener scenario.listener_action=mpe \
#     +algo=maddpg_comm +experiment=maddpg_reference experiment.num_envs=40 \
#     algo.updates_per_batch=10
defaults:
  - maddpg_onehot
  - _self_
n_steps: 5
signalling: 1.0
buffer_size: 200000
