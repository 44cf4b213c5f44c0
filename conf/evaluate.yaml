# python -m marine_rl.evaluate <run dir | model | checkpoint> [episodes=N] [seed=S] [+channel=<name>]
#                              [channel.<field>=<value>] [render=true] [save_trajectories=true]
# Fields and defaults: marine_rl.config.run.EvaluateConfig. Outputs go to the Hydra run dir below
# (or output_dir=…), never into the evaluated model's directory unless output_dir points there.
defaults:
  - evaluate_schema
  - _self_

hydra:
  job:
    chdir: false
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/evaluate/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
