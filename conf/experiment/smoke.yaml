# A tiny budget for smoke tests: a few batches, evaluation and checkpoint at the end.
frames: 1000
num_envs: 8
eval_interval: 1000
eval_episodes: 16
final_eval_episodes: 32
checkpoint_interval: 1000
progress: false
