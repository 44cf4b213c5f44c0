# IPPO: MAPPO with each agent's critic on its own observation and received message (TorchRL IPPOLoss).
defaults:
  - mappo
  - _self_
name: ippo
