# Lined-up with a distractor (issue 18, the seed's added object): the lined-up scene plus a
# fourth cylinder at the table centre, never a pick target; imitation.closed_loop paints it
# in a colour no training trial had (DISTRACTOR_RGBA). Closed-loop evaluation only.
# World frame (docs/CONVENTIONS.md): origin at the centre of the table top, +x away
# from the operator, +y to the operator's left, z up. Index 0 is the rear (top of
# the screen), the last index the front.
configuration: lined_up
table:
  size: [1.0, 1.3, 0.05]        # x (depth), y (width), thickness [m]; the top is z = 0
pickables:
  radius: 0.05                  # paper: 5 cm radius
  height: 0.20                  # paper: 20 cm high
  mass: 0.25                    # [kg]; not in the paper: a light plastic cylinder
  friction: 0.8
  positions:                    # cylinder axes (x, y) [m]; paper: 30 cm apart, on the left
    - [0.30, 0.25]
    - [0.00, 0.25]
    - [-0.30, 0.25]
    - [0.00, 0.00]                # the distractor (index 3)
place_targets:
  radius: 0.06                  # disk radius [m] (display only; not a collision body)
  thickness: 0.002
  positions:                    # on the right, 0 top (rear), 1 middle, 2 bottom (front)
    - [0.30, -0.25]
    - [0.00, -0.25]
    - [-0.30, -0.25]
colors:                         # RGBA palette; permuted anew every trial (paper §3.2)
  - [0.85, 0.15, 0.15, 1.0]
  - [0.15, 0.65, 0.20, 1.0]
  - [0.15, 0.30, 0.90, 1.0]
  - [0.95, 0.85, 0.10, 1.0]       # replaced by DISTRACTOR_RGBA on the distractor
rest_pose:                      # TCP pose the controller must return to (fixation phase)
  position: [-0.40, 0.0, 0.30]
  orientation: [0.0, 0.0, 0.0, 1.0]
viewer:                         # the operator's eye / the camera that renders the screen
  position: [-1.1, 0.0, 0.75]   # in front of the table (-x), above it
  look_at: [0.05, 0.0, 0.0]
  hfov_deg: 44.0                # paper: 1.21 m wide screen at 1.5 m -> 2 atan(0.605 / 1.5)
workspace:                      # bounds of a commanded TCP position [m]; outside is clamped
  min: [-0.60, -0.70, 0.005]
  max: [0.60, 0.70, 0.60]
protocol:
  pick_timeout_s: 20.0
  place_timeout_s: 20.0
  rest_tolerance_m: 0.04
  success_radius_m: 0.10        # paper: released within 10 cm of the disk
  max_grasp_attempts: 3
