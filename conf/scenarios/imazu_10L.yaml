# The 22 Imazu cases of imazu.yaml (same encoding, same target headings: see its header),
# compressed to the collision scenario's training geometry: ships start 10 L from P (the sampler
# starts them 6.4-12.9 L out) and goals lie 5 L beyond it (the sampler: 4.3 L), 40-step
# episodes. At this scale the shallowest pairs (courses 10 degrees apart: cases 6, 12, 14, 17)
# start 1.7 L apart, inside the 2 L safe passing distance, so those cases cannot pass; the file
# separates what a policy does with the encounters from what it does with imazu.yaml's larger
# distances.
name: imazu_10L
source: Imazu (1987); encoding of Sawada et al. (2021), Table 4; scaled to 10 L
units: ship_lengths
heading_jitter_deg: 0.0
cases:
  - name: "1"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [10.0, 0.0], heading_deg: 180, speed: 1, goal: [-5.0, 0.0]}
  - name: "2"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
  - name: "3"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-7.0, 0.0], heading_deg: 0, speed: 0.7, goal: [3.5, 0.0]}
  - name: "4"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-7.071, -7.071], heading_deg: 45, speed: 1, goal: [3.536, 3.536]}
  - name: "5"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [10.0, 0.0], heading_deg: 180, speed: 1, goal: [-5.0, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
  - name: "6"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-9.848, 1.736], heading_deg: -10, speed: 1, goal: [4.924, -0.868]}
      - {position: [-7.071, 7.071], heading_deg: -45, speed: 1, goal: [3.536, -3.536]}
  - name: "7"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-7.0, 0.0], heading_deg: 0, speed: 0.7, goal: [3.5, 0.0]}
      - {position: [-7.071, 7.071], heading_deg: -45, speed: 1, goal: [3.536, -3.536]}
  - name: "8"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [10.0, 0.0], heading_deg: 180, speed: 1, goal: [-5.0, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
  - name: "9"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
      - {position: [-8.66, 5.0], heading_deg: -30, speed: 1, goal: [4.33, -2.5]}
  - name: "10"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
      - {position: [-9.659, -2.588], heading_deg: 15, speed: 1, goal: [4.83, 1.294]}
  - name: "11"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [0.0, -10.0], heading_deg: 90, speed: 1, goal: [0.0, 5.0]}
      - {position: [-8.66, 5.0], heading_deg: -30, speed: 1, goal: [4.33, -2.5]}
  - name: "12"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [10.0, 0.0], heading_deg: 180, speed: 1, goal: [-5.0, 0.0]}
      - {position: [-9.848, -1.736], heading_deg: 10, speed: 1, goal: [4.924, 0.868]}
      - {position: [-7.071, 7.071], heading_deg: -45, speed: 1, goal: [3.536, -3.536]}
  - name: "13"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [10.0, 0.0], heading_deg: 180, speed: 1, goal: [-5.0, 0.0]}
      - {position: [-9.848, -1.736], heading_deg: 10, speed: 1, goal: [4.924, 0.868]}
      - {position: [-7.071, -7.071], heading_deg: 45, speed: 1, goal: [3.536, 3.536]}
  - name: "14"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
      - {position: [-9.848, 1.736], heading_deg: -10, speed: 1, goal: [4.924, -0.868]}
      - {position: [-7.071, 7.071], heading_deg: -45, speed: 1, goal: [3.536, -3.536]}
  - name: "15"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-7.0, 0.0], heading_deg: 0, speed: 0.7, goal: [3.5, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
      - {position: [-7.071, 7.071], heading_deg: -45, speed: 1, goal: [3.536, -3.536]}
  - name: "16"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [0.0, -10.0], heading_deg: 90, speed: 1, goal: [0.0, 5.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
      - {position: [-4.95, -4.95], heading_deg: 45, speed: 0.7, goal: [2.475, 2.475]}
  - name: "17"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-7.0, 0.0], heading_deg: 0, speed: 0.7, goal: [3.5, 0.0]}
      - {position: [-9.848, -1.736], heading_deg: 10, speed: 1, goal: [4.924, 0.868]}
      - {position: [-7.071, 7.071], heading_deg: -45, speed: 1, goal: [3.536, -3.536]}
  - name: "18"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [7.071, 7.071], heading_deg: -135, speed: 1, goal: [-3.536, -3.536]}
      - {position: [-9.659, 2.588], heading_deg: -15, speed: 1, goal: [4.83, -1.294]}
      - {position: [-8.66, 5.0], heading_deg: -30, speed: 1, goal: [4.33, -2.5]}
  - name: "19"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [7.071, 7.071], heading_deg: -135, speed: 1, goal: [-3.536, -3.536]}
      - {position: [-9.659, -2.588], heading_deg: 15, speed: 1, goal: [4.83, 1.294]}
      - {position: [-9.659, 2.588], heading_deg: -15, speed: 1, goal: [4.83, -1.294]}
  - name: "20"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-7.0, 0.0], heading_deg: 0, speed: 0.7, goal: [3.5, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
      - {position: [-9.659, 2.588], heading_deg: -15, speed: 1, goal: [4.83, -1.294]}
  - name: "21"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
      - {position: [-9.659, -2.588], heading_deg: 15, speed: 1, goal: [4.83, 1.294]}
      - {position: [-9.659, 2.588], heading_deg: -15, speed: 1, goal: [4.83, -1.294]}
  - name: "22"
    ships:
      - {position: [-10.0, 0.0], heading_deg: 0, speed: 1, goal: [5.0, 0.0]}
      - {position: [-7.0, 0.0], heading_deg: 0, speed: 0.7, goal: [3.5, 0.0]}
      - {position: [0.0, 10.0], heading_deg: -90, speed: 1, goal: [0.0, -5.0]}
      - {position: [-8.66, 5.0], heading_deg: -30, speed: 1, goal: [4.33, -2.5]}
