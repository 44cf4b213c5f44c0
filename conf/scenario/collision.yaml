# Scenario "collision" (SPEC §A): fields of marine_rl.envs.collision.CollisionConfig
# (encounter sampler + rewards). Lengths in m, times in s, angles in degrees. docs/scenarios.md.
name: collision
r1: 45.0
r2: 90.0
weight_head_on: 1.0
weight_crossing: 1.0
weight_overtaking: 1.0
speed: 1.179
overtaken_speed_ratio_min: 0.55
overtaken_speed_ratio_max: 0.7
goal_distance: 30.0
radius_jitter: 4.0
bow_crossing_prob: 0.25
heading_jitter_deg: 1.0
head_on_jitter_deg: 3.0
crossing_course_min_deg: 45.0
crossing_course_max_deg: 135.0
overtaking_course_jitter_deg: 10.0
n_ships: 2
message_dim: 3
cooperative: true
ship: usv7
control_dt: 4.0
physics_dt: 1.5         # RK4 substep limit: 3 substeps per 4 s step (benchmarks/integrator_accuracy.py)
compile_physics: false  # torch.compile the MMG control step (about 1 min to compile at start)
max_steps: 40
goal_radius: 10.0
r_goal: 10.0
lambda_goal: -0.01
r_colregs: 0.2
turn_threshold_deg: 1.0
r_collision: 10.0
collision_distance: null
end_on_collision: true
