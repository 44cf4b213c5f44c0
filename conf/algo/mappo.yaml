# MAPPO: per-group TanhNormal actors, critics on the global state, multi-agent GAE, clipped PPO
# objective (TorchRL MAPPOLoss). Fields and defaults: marine_rl.config.algo.MAPPOConfig.
defaults:
  - mappo_schema
  - _self_
