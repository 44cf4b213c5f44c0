# Scenario "navigation": a speaker tells the ships by messages which landmark to reach
# (docs/scenarios.md). Fields, units and defaults: marine_rl.config.scenario.NavigationConfig;
# `--cfg job` prints them.
defaults:
  - navigation_schema
  - _self_
