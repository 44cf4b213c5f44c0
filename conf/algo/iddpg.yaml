# IDDPG ("DDPG" in the paper): MADDPG with each critic on its own observation and action.
defaults:
  - maddpg
  - _self_
name: iddpg
