# The other transcriptions of Imazu cases 12 and 22 (imazu.yaml keeps the first of each; the
# project's research notes list the sources), in imazu.yaml's encoding and scale.
name: imazu_variants
source: Imazu (1987); alternative transcriptions of cases 12 and 22
units: ship_lengths
heading_jitter_deg: 0.0
max_steps: 60
cases:
  - name: "12b"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-14.142, 14.142], heading_deg: -45, speed: 1, goal: [7.071, -7.071]}
      - {position: [-19.696, 3.473], heading_deg: -10, speed: 1, goal: [9.848, -1.736]}
  - name: "12c"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [20.0, 0.0], heading_deg: 180, speed: 1, goal: [-10.0, 0.0]}
      - {position: [-14.142, 14.142], heading_deg: -45, speed: 1, goal: [7.071, -7.071]}
      - {position: [-19.696, 3.473], heading_deg: -10, speed: 1, goal: [9.848, -1.736]}
  - name: "22b"
    ships:
      - {position: [-20.0, 0.0], heading_deg: 0, speed: 1, goal: [10.0, 0.0]}
      - {position: [-14.0, 0.0], heading_deg: 0, speed: 0.7, goal: [7.0, 0.0]}
      - {position: [-14.142, 14.142], heading_deg: -45, speed: 1, goal: [7.071, -7.071]}
      - {position: [0.0, 20.0], heading_deg: -90, speed: 1, goal: [0.0, -10.0]}
