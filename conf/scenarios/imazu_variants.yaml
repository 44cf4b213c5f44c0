# The other transcriptions of Imazu cases 12 and 22 (imazu.yaml keeps the first of each; the
# project's research notes list the sources), in imazu.yaml's encoding and scale.
name: imazu_variants
source: Imazu (1987); alternative transcriptions of cases 12 and 22
units: ship_lengths
heading_jitter_deg: 0.0
cases:
  - name: "12b"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-7.071, 7.071], heading_deg: -45, speed: 1, goal: [3.536, -3.536]}
      - {position: [-9.848, 1.736], heading_deg: -10, speed: 1, goal: [4.924, -0.868]}
  - name: "12c"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [10.0, 0.0], heading_deg: 180, speed: 1, goal: [-5.0, 0.0]}
      - {position: [-7.071, 7.071], heading_deg: -45, speed: 1, goal: [3.536, -3.536]}
      - {position: [-9.848, 1.736], heading_deg: -10, speed: 1, goal: [4.924, -0.868]}
  - name: "22b"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-7.0, 0.0], heading_deg: 0, speed: 0.7, goal: [3.5, 0.0]}
      - {position: [-7.071, 7.071], heading_deg: -45, speed: 1, goal: [3.536, -3.536]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
