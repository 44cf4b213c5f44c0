# A Ray cluster (hydra-ray-launcher, `pip install hydra-ray-launcher`): `-m hydra/launcher=ray_cluster …`
defaults:
  - ray
ray:
  remote:
    num_cpus: 2
