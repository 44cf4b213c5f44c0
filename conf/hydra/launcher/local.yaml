# Parallel jobs on this machine (Hydra's joblib launcher): `-m hydra/launcher=local seed=0,1,2,3`
defaults:
  - joblib
n_jobs: 2
