# A channel between two walls narrower than the formation: the swarm passes only by
# deforming through the pendulum law (15)-(16) and recovers its shape afterwards.
name: narrow_passage
description: >
  A virtual leader and three robots in a star (0 -> {1, 2, 3}): robots 1 and 2
  flank the leader's wake 1.29 m apart, robot 3 trails. The channel between two
  walls at x = 4..7 m is 1.0 m wide, narrower than the formation (1.59 m over the
  robots' hulls). The obstacle force swings links 1 and 2 towards the wake, the
  restoring term swings them back after the exit.
tick_hz: 20
settle_s: 10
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
    - [11.0, 0.0, 0.0]
robots:
  - {id: 1, initial: [-0.9, 0.5, 0.0]}
  - {id: 2, initial: [-0.6, -0.8, 0.0]}
  - {id: 3, initial: [-1.6, 0.2, 0.0]}
links:
  - {parent: 0, child: 1, alpha: 140deg, beta: 0, d: 1.0}
  - {parent: 0, child: 2, alpha: 220deg, beta: 0, d: 1.0}
  - {parent: 0, child: 3, alpha: 180deg, beta: 0, d: 1.8}
obstacles:
  - {name: wall_north, type: box, lo: [4.0, 0.5, -1.0], hi: [7.0, 2.5, 1.0]}
  - {name: wall_south, type: box, lo: [4.0, -2.5, -1.0], hi: [7.0, -0.5, 1.0]}
control:
  k: 0.5
  omega: 0.5
  feedforward: true
apf:
  eta: 0.002
  d0: 0.03
  d_r: 0.4
  d_sen: 1.5
  f_max: 1.0
  delta: 0.05
trigger:
  sigma: 1.0
  gamma: 0.5          # the bound for a star is 0.5
  c0: 0.02
  reset_on_cruise: true
pendulum:
  enabled: true
  m: 1.0
  k_g: 0.3
  max_deflection: 0.8
physics:
  actuator_tau: 0.1
  rate_hz: 50
localization:
  std_m: 0.01
  depth_std_m: 0.01
  rate_hz: 10
camera:
  rate_hz: 10
  follow: true
  view_m: [6.0, 4.8]
  px_per_m: 100
  fix_std_m: 0.003
  depth_std_m: 0.005
