# MADDPG (SPEC L1): centralised critics over all groups. null = scenario default
# (paper Table 1: marine_rl.algos.maddpg.SCENARIO_DEFAULTS).
name: maddpg
actor_hidden: null
critic_hidden: null
lr_actor: null
lr_critic: null
batch_size: null
gamma: 0.95
tau: 0.01
buffer_size: 1000000
updates_per_batch: null
warmup_frames: 0
share_params: true
ou_sigma: null
ou_theta: 0.15
noise_init: 1.0
noise_end: 0.1
noise_anneal_frames: null
grad_clip: 1.0
action_penalty: 0.001
logit_penalty: null     # pre-squash output penalty; null = scenario default
bit_exploration: ou     # bsc bits while collecting: ou (argmax, the OU noise flips them) or gumbel (sampled)
bit_gradient: straight_through  # actor update through a bit: straight_through or relaxed
gumbel_tau: 1.0
