# A SLURM cluster (hydra-submitit-launcher, `pip install "marine_rl[slurm]"`):
# `-m hydra/launcher=slurm hydra.launcher.partition=<yours> seed=0,1,2,3,4`
defaults:
  - submitit_slurm
timeout_min: 120
cpus_per_task: 2
tasks_per_node: 1
mem_gb: 8
