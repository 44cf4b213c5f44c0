# Scenario "collision" set up for safe passing among ships that see each other (RESULTS.md, F
# rows; docs/scenarios.md): observations in the own ship's frame, AIS sensing of the 3 nearest
# ships, and overtaking goals 3 ship lengths apart (the paper's geometry puts them 9-14 m, about
# 1.7 L, apart on one line, so a "success" there ends almost alongside). The paper's experiments
# (X1-X12) run on +scenario=collision.
defaults:
  - collision_schema
  - _self_

frame: ego
sensing: ais
overtaking_goal_gap: 21.0  # m = 3 L of the 7 m hull
