seed: 0
device: cpu
scenario:
  name: mpe_speaker_listener
  max_cycles: 25
  reach_distance: 0.115
  listener_action: mpe
  discrete_actions: false
algo:
  name: maddpg
  actor_hidden:
  - 64
  - 64
  critic_hidden:
  - 64
  - 64
  lr_actor: 0.01
  lr_critic: 0.01
  batch_size: 1024
  gamma: 0.95
  tau: 0.01
  buffer_size: 200000
  updates_per_batch: 10
  warmup_frames: 25600
  n_steps: 5
  share_params: true
  fleet: false
  ou_sigma: 0.5
  ou_theta: 0.15
  noise_init: 1.0
  noise_end: 0.1
  noise_anneal_frames: null
  grad_clip: 0.5
  grad_clip_mode: tensor
  action_penalty: 0.0
  logit_penalty: 0.001
  bit_exploration: ou
  bit_gradient: straight_through
  action_head: gumbel
  action_head_groups: null
  gumbel_eval: softmax
  gumbel_tau: 1.0
  gumbel_hard: true
  gumbel_hard_groups: null
  gumbel_target: sample
  signalling: 1.0
  autocast: none
channel: null
experiment:
  frames: 1500000
  num_envs: 40
  eval_interval: 50000
  eval_episodes: 200
  final_eval_episodes: 1000
  eval_seed: 10000
  checkpoint_interval: 50000
  threads: 1
  progress: false
  keep_best: false
  output_dir: /work/main/runs/X12/maddpg_comm_s0
  loggers:
  - tensorboard
  log_animation: false
  save_buffer: true
  keep_checkpoints: 1
  init_from: null
