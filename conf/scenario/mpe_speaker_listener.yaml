# Scenario "mpe_speaker_listener": mpe2's simple_speaker_listener_v4 through TorchRL's
# PettingZooWrapper, the MADDPG paper's benchmark. Distances in mpe2 world units. Fields and
# defaults: marine_rl.config.scenario.MPESpeakerListenerConfig; `--cfg job` prints them.
defaults:
  - mpe_speaker_listener_schema
  - _self_
