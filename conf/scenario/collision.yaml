# Scenario "collision": ships blind to each other exchange messages to reach their goals and pass
# as COLREGs require (docs/scenarios.md). Fields, units and defaults:
# marine_rl.config.scenario.CollisionConfig; `--cfg job` prints them.
defaults:
  - collision_schema
  - _self_
