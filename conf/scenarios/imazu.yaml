# The Imazu problem: 22 standard encounters of 2-4 ships (Imazu 1987), in the common encoding of
# Sawada, Sato & Majima (2021, J. Mar. Sci. Technol. 26:509-524, Table 4, as transcribed in the
# project's research notes): the own ship (first ship) heads north (000°) towards its goal; every
# target sails a straight course through the meeting point P (the origin) and arrives there at
# the same time as the own ship; a slow target (marked s in the table) sails at 0.7 of the speed.
# Target headings per case (degrees, nautical): 1: 180 | 2: -90 | 3: 0s | 4: 45 | 5: 180, -90 |
# 6: -10, -45 | 7: 0s, -45 | 8: 180, -90 | 9: -90, -30 | 10: -90, 15 | 11: 90, -30 |
# 12: 180, 10, -45 | 13: 180, 10, 45 | 14: -90, -10, -45 | 15: 0s, -90, -45 | 16: 90, -90, 45s |
# 17: 0s, 10, -45 | 18: -135, -15, -30 | 19: -135, 15, -15 | 20: 0s, -90, -15 |
# 21: -90, 15, -15 | 22: 0s, -90, -30. Cases 12 and 22 are transcribed differently elsewhere:
# their variants are imazu_variants.yaml. Cases 5 and 8 coincide in any encoding where every
# ship arrives at once (the original differs only in timing).
#
# Scaled to the hull by ship lengths: ships start 20 L from P instead of Imazu's 6 NM (about
# 35 L), so that the trip fits in 60 steps of 4 s at the cruise speed (max_steps below), while
# the two ships of the shallowest pair (courses 10 degrees apart, cases 6, 12, 14, 17) still
# start 2 * 20 * sin(5 deg) = 3.5 L apart, outside the 2 L safe passing distance (at 10 L they
# would start 1.7 L apart, already too close). Goals lie 10 L beyond P (the own ship's goal);
# a slow target starts at 0.7 * 20 L and its goal lies 0.7 * 10 L beyond P, so that it meets P
# with the others. Speeds are fractions of the cruise speed. Every ship is learned and talks;
# `scenario.file_targets=hold` makes the targets hold course and stay silent (docs/scenarios.md,
# "Scenario files").
name: imazu
source: Imazu (1987); encoding of Sawada et al. (2021), Table 4
units: ship_lengths
heading_jitter_deg: 0.0
max_steps: 60  # control steps per episode (the collision scenario's 40 are 189 m at cruise)
cases:
  - name: "1"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [20.0, 0.0], heading_deg: 180, speed: 1, goal: [-10.0, 0.0]}
  - name: "2"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
  - name: "3"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-14.0, 0.0], heading_deg: 0, speed: 0.7, goal: [7.0, 0.0]}
  - name: "4"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-14.142, -14.142], heading_deg: 45, speed: 1, goal: [7.071, 7.071]}
  - name: "5"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [20.0, 0.0], heading_deg: 180, speed: 1, goal: [-10.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
  - name: "6"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-19.696, 3.473], heading_deg: -10, speed: 1, goal: [9.848, -1.736]}
      - {position: [-14.142, 14.142], heading_deg: -45, speed: 1, goal: [7.071, -7.071]}
  - name: "7"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-14.0, 0.0], heading_deg: 0, speed: 0.7, goal: [7.0, 0.0]}
      - {position: [-14.142, 14.142], heading_deg: -45, speed: 1, goal: [7.071, -7.071]}
  - name: "8"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [20.0, 0.0], heading_deg: 180, speed: 1, goal: [-10.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
  - name: "9"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
      - {position: [-17.321, 10.0], heading_deg: -30, speed: 1, goal: [8.66, -5.0]}
  - name: "10"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
      - {position: [-19.319, -5.176], heading_deg: 15, speed: 1, goal: [9.659, 2.588]}
  - name: "11"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [0.0, -20.0], heading_deg: 90, speed: 1, goal: [0.0, 10.0]}
      - {position: [-17.321, 10.0], heading_deg: -30, speed: 1, goal: [8.66, -5.0]}
  - name: "12"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [20.0, 0.0], heading_deg: 180, speed: 1, goal: [-10.0, 0.0]}
      - {position: [-19.696, -3.473], heading_deg: 10, speed: 1, goal: [9.848, 1.736]}
      - {position: [-14.142, 14.142], heading_deg: -45, speed: 1, goal: [7.071, -7.071]}
  - name: "13"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [20.0, 0.0], heading_deg: 180, speed: 1, goal: [-10.0, 0.0]}
      - {position: [-19.696, -3.473], heading_deg: 10, speed: 1, goal: [9.848, 1.736]}
      - {position: [-14.142, -14.142], heading_deg: 45, speed: 1, goal: [7.071, 7.071]}
  - name: "14"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
      - {position: [-19.696, 3.473], heading_deg: -10, speed: 1, goal: [9.848, -1.736]}
      - {position: [-14.142, 14.142], heading_deg: -45, speed: 1, goal: [7.071, -7.071]}
  - name: "15"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-14.0, 0.0], heading_deg: 0, speed: 0.7, goal: [7.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
      - {position: [-14.142, 14.142], heading_deg: -45, speed: 1, goal: [7.071, -7.071]}
  - name: "16"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [0.0, -20.0], heading_deg: 90, speed: 1, goal: [0.0, 10.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
      - {position: [-9.899, -9.899], heading_deg: 45, speed: 0.7, goal: [4.95, 4.95]}
  - name: "17"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-14.0, 0.0], heading_deg: 0, speed: 0.7, goal: [7.0, 0.0]}
      - {position: [-19.696, -3.473], heading_deg: 10, speed: 1, goal: [9.848, 1.736]}
      - {position: [-14.142, 14.142], heading_deg: -45, speed: 1, goal: [7.071, -7.071]}
  - name: "18"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [14.142, 14.142], heading_deg: -135, speed: 1, goal: [-7.071, -7.071]}
      - {position: [-19.319, 5.176], heading_deg: -15, speed: 1, goal: [9.659, -2.588]}
      - {position: [-17.321, 10.0], heading_deg: -30, speed: 1, goal: [8.66, -5.0]}
  - name: "19"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [14.142, 14.142], heading_deg: -135, speed: 1, goal: [-7.071, -7.071]}
      - {position: [-19.319, -5.176], heading_deg: 15, speed: 1, goal: [9.659, 2.588]}
      - {position: [-19.319, 5.176], heading_deg: -15, speed: 1, goal: [9.659, -2.588]}
  - name: "20"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-14.0, 0.0], heading_deg: 0, speed: 0.7, goal: [7.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
      - {position: [-19.319, 5.176], heading_deg: -15, speed: 1, goal: [9.659, -2.588]}
  - name: "21"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
      - {position: [-19.319, -5.176], heading_deg: 15, speed: 1, goal: [9.659, 2.588]}
      - {position: [-19.319, 5.176], heading_deg: -15, speed: 1, goal: [9.659, -2.588]}
  - name: "22"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-14.0, 0.0], heading_deg: 0, speed: 0.7, goal: [7.0, 0.0]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
      - {position: [-17.321, 10.0], heading_deg: -30, speed: 1, goal: [8.66, -5.0]}
