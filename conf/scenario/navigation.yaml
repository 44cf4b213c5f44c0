# Scenario "navigation" (SPEC §N): fields of marine_rl.envs.navigation.NavigationConfig.
# Lengths in m, times in s, angles in degrees. Calibration: docs/scenarios.md.
name: navigation
n_ships: 1
n_landmarks: 3
message_dim: null
ship: usv7
control_dt: 3.0
physics_dt: 1.5         # RK4 substep limit: 2 substeps per 3 s step (benchmarks/integrator_accuracy.py)
compile_physics: false  # torch.compile the MMG control step (about 1 min to compile at start)
max_steps: 25
goal_radius: 10.0
r_goal: 10.0
lambda_goal: -0.01
start_speed: 0.6
heading_jitter_deg: 10.0
sector_deg: 120.0
landmark_distance_min: 30.0
landmark_distance_max: 50.0
min_separation: 25.0
ship_spacing: 15.0
