# Scenario "mpe_speaker_listener" (SPEC E4): mpe2's simple_speaker_listener_v4 with continuous
# actions through TorchRL's PettingZooWrapper; fields of marine_rl.envs.mpe.MPESpeakerListenerConfig.
# Distances in mpe2 world units (entities start uniformly in [-1, 1]^2).
name: mpe_speaker_listener
max_cycles: 25          # steps per episode (mpe2 default, as in the MADDPG paper)
reach_distance: 0.115   # target reached: final listener-goal distance < listener size 0.075 + landmark size 0.04
listener_action: xy     # xy: listener force (x, y) in [-1,1]^2 (same dynamics, no redundant encoding); mpe: mpe2's 5 values
