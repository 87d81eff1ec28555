# A lagoon with a steady cross current: six robots in a V, an S-shaped path (a lane
# change), three spheres and a pier (a box) placed ON robots' nominal paths. The
# safety filter and the current estimate (docs/SAFETY.md) are what keep it contact-free
# and without a steady formation error; `--no-safety` shows the paper's controller.
name: lagoon
description: >
  A virtual leader and six robots in a V (0 -> {1, 2}, 1 -> 3 -> 5, 2 -> 4 -> 6), an
  S-shaped path (east, a diagonal lane change north-east, east again) through a
  18 x 9 m lagoon with a steady 3 cm/s cross current towards -y. Spheres sit on the
  nominal paths of robots 3, 6 and 2 (0-0.05 m off them), a 0.5 x 0.35 m pier on
  robot 5's path.
tick_hz: 20
settle_s: 30
planar: true
robot_defaults:
  radius: 0.15
  max_speed: 0.6
leader:
  id: 0
  speed: 0.25
  start_s: 2.0
  waypoints:
    - [0.0, 0.0, 0.0]
    - [4.0, 0.0, 0.0]
    - [6.0, 1.5, 0.0]
    - [8.0, 3.0, 0.0]
    - [12.0, 3.0, 0.0]
robots:                     # within 0.1 m of their desired places
  - {id: 1, initial: [-0.9, 0.55, 0.0]}
  - {id: 2, initial: [-0.85, -0.45, 0.0]}
  - {id: 3, initial: [-1.7, 1.05, 0.0]}
  - {id: 4, initial: [-1.75, -0.95, 0.0]}
  - {id: 5, initial: [-2.7, 1.0, 0.0]}
  - {id: 6, initial: [-2.75, -1.05, 0.0]}
links:
  - {parent: 0, child: 1, alpha: 150deg, beta: 0, d: 1.0}
  - {parent: 0, child: 2, alpha: 210deg, beta: 0, d: 1.0}
  - {parent: 1, child: 3, alpha: 0deg, beta: 0, d: 1.0}
  - {parent: 2, child: 4, alpha: 0deg, beta: 0, d: 1.0}
  - {parent: 3, child: 5, alpha: 30deg, beta: 0, d: 1.0}
  - {parent: 4, child: 6, alpha: -30deg, beta: 0, d: 1.0}
obstacles:
  # robot 3's path on the first leg: (leader x + ...) - (1.73, -1.0)
  - {name: buoy_a, type: sphere, center: [1.3, 1.03, 0.0], radius: 0.25}
  # robot 6's path on the first leg
  - {name: buoy_b, type: sphere, center: [1.9, -1.0, 0.0], radius: 0.2}
  # robot 2's path on the lane change
  - {name: rock, type: sphere, center: [6.13, 1.75, 0.0], radius: 0.2}
  # robot 5's path on the last leg
  - {name: pier, type: box, lo: [8.0, 3.83, -0.5], hi: [8.5, 4.18, 0.5]}
tank:                       # the lagoon's shores, bed and surface
  lo: [-4.0, -3.0, -1.0]
  hi: [14.0, 6.0, 1.0]
control:
  k: 0.5
  omega: 0.5
  feedforward: true
apf:
  eta: 0.002
  d0: 0.05
  d_r: 0.5
  d_sen: 2.0
  f_max: 1.0
  delta: 0.1
trigger:
  sigma: 1.0
  gamma: 0.2
  c0: 0.012
  reset_on_cruise: true
  min_interval: 0.0
pendulum:
  enabled: true
  m: 1.0
  k_g: 0.5
  max_deflection: 0.8
physics:
  actuator_tau: 0.1
  rate_hz: 50
  current: {mean: [0.0, -0.03, 0.0], std: 0.0, tau: 5.0}
localization:
  std_m: 0.005
  depth_std_m: 0.005
  rate_hz: 20
  q: 0.0002
safety:
  enabled: true
  gamma: 2.0
  margin: 0.03
camera:
  rate_hz: 10
  follow: false
  center: [5.0, 1.5]
  view_m: [19.0, 10.0]
  px_per_m: 60
  fix_std_m: 0.003
  depth_std_m: 0.005
