# IPPO (SPEC L2): MAPPO with each agent's critic on its own observation (+ received message)
# (torchrl IPPOLoss). Schema: marine_rl.algos.mappo.MAPPOConfig.
name: ippo
actor_hidden: [64, 64]
critic_hidden: [128, 128]
lr: 0.005
clip_epsilon: 0.2
entropy_coeff: 0.001
critic_coeff: 1.0
loss_critic_type: l2
gamma: 0.95
lmbda: 0.95
epochs: 10
minibatch_size: 400
max_grad_norm: 1.0
normalize_advantage: true
value_norm: true
init_scale: 1.0
share_params: true
