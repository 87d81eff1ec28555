# Two formations whose paths cross: robot-robot safety. The scenario format has one
# virtual leader, so the two formations are its two sub-trees (1 -> 3 and 2 -> 4), and
# each starts on the other's side: to reach their places they swim through each other,
# head-on, while the leader moves off.
name: crossing
description: >
  A virtual leader and two formations of two robots, 0 -> 1 -> 3 (north of the leader's
  path) and 0 -> 2 -> 4 (south). Each formation starts on the wrong side, so robots 1
  and 2, and 3 and 4, meet head-on in the middle. The safety filter's pairwise barriers
  (each robot takes half) keep them apart; the potential field alone (--no-safety)
  does not guarantee it.
tick_hz: 20
settle_s: 15
planar: true
robot_defaults:
  radius: 0.15
  max_speed: 0.6
leader:
  id: 0
  speed: 0.2
  start_s: 2.0
  waypoints:
    - [0.0, 0.0, 0.0]
    - [6.0, 0.0, 0.0]
robots:
  - {id: 1, initial: [-0.3, -1.5, 0.0]}
  - {id: 2, initial: [-0.3, 1.5, 0.0]}
  - {id: 3, initial: [-1.3, -1.5, 0.0]}
  - {id: 4, initial: [-1.3, 1.5, 0.0]}
links:
  - {parent: 0, child: 1, alpha: 90deg, beta: 0, d: 1.5}
  - {parent: 0, child: 2, alpha: -90deg, beta: 0, d: 1.5}
  - {parent: 1, child: 3, alpha: 90deg, beta: 0, d: 1.0}
  - {parent: 2, child: 4, alpha: -90deg, beta: 0, d: 1.0}
obstacles: []
tank:
  lo: [-4.0, -4.0, -1.0]
  hi: [10.0, 4.0, 1.0]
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
  c0: 0.02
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
localization:
  std_m: 0.005
  depth_std_m: 0.005
  rate_hz: 20
  q: 0.0002
camera:
  rate_hz: 10
  follow: false
  center: [3.0, 0.0]
  view_m: [15.0, 9.0]
  px_per_m: 70
  fix_std_m: 0.003
  depth_std_m: 0.005
