# python -m marine_rl.evaluate <run dir | model | checkpoint> [episodes=N] [seed=S] [+channel=<name>]
#                              [channel.<field>=<value>] [render=true] [save_trajectories=true]
# Fields and defaults: marine_rl.config.run.EvaluateConfig. Outputs go to the Hydra run dir below
# (or output_dir=…), never into the evaluated model's directory unless output_dir points there.
defaults:
  - evaluate_schema
  - override hydra/job_logging: disabled  # the run writes its own train.log, after its checks
  - _self_

hydra:
  output_subdir: null  # nothing in the run dir before the run's checks pass (config.yaml is ours)
  job:
    chdir: false
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/evaluate/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
