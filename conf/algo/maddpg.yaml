# MADDPG: centralised critics over all groups. Fields and defaults: marine_rl.config.algo.MADDPGConfig;
# a field left null takes the scenario's default (marine_rl.config.registry), shown by `--cfg job`.
defaults:
  - maddpg_schema
  - _self_
