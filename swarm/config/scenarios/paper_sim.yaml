# Section IV of the paper: three ASRs and one virtual ASR, topology (17), two spheres.
# Values the paper gives are marked [paper]; every other value is chosen here and
# explained in docs/SCENARIOS.md.
name: paper_sim
description: >
  The paper's simulation (section IV): a virtual leader and three robots in the
  tree 4 -> 1 -> {2, 3}, two sphere obstacles. The leader's path is chosen so that
  each obstacle puts one robot into avoidance mode (robot 3 at the first, robot 1
  at the second), then leaves 15 s of open water before the run ends.
tick_hz: 100          # control tick, Hz: what reductions are measured against (docs/MATH.md §9)
settle_s: 10          # seconds after the leader stops
planar: false
robot_defaults:
  radius: 0.15        # m: the ASR is a 0.3 m sphere [paper, table I]
  max_speed: 0.6      # m/s: maximum swimming speed [paper, table I]
leader:
  id: 4               # the virtual ASR is row 4 of D in (17) [paper]
  speed: 0.4          # m/s
  start_s: 2.0        # s of hold at the start while the robots gather
  waypoints:
    - [0.0, 0.0, 0.0]
    - [5.08, 7.77, 0.0]
    - [10.28, 7.64, 0.0]
    - [11.56, 4.50, 0.0]
    - [13.06, 0.80, 0.0]
robots:               # start 0.2-0.4 m off their desired positions
  - {id: 1, initial: [-1.0, -0.5, 0.0]}
  - {id: 2, initial: [-1.2, 0.3, 0.8]}
  - {id: 3, initial: [-2.4, 0.4, 0.1]}
links:                # (alpha, beta, d) of section IV [paper], columns of D in (17)
  - {parent: 4, child: 1, alpha: 5pi/4, beta: 0, d: 1.0}
  - {parent: 1, child: 2, alpha: 3pi/2, beta: pi/4, d: 1.4142135623730951}
  - {parent: 1, child: 3, alpha: 3pi/2, beta: 0, d: 2.0}
obstacles:
  - {name: sphere_a, type: sphere, center: [5, 9, 0], radius: 0.2}    # [paper]
  - {name: sphere_b, type: sphere, center: [11, 5, 0], radius: 0.2}   # [paper]
control:
  k: 0.5              # 1/s formation gain
  omega: 0.5          # weight of the formation term in avoidance mode (13)
  feedforward: true   # docs/MATH.md §7 deviation: parent's broadcast velocity
apf:
  eta: 0.002          # m^3/s: |F| = delta at s ~ 0.26 m, |F| = 0.39 m/s at 0.2 m
  d0: 0.05            # m safety distance
  d_r: 0.5            # m protection distance
  d_sen: 2.0          # m sensing radius
  f_max: 1.0          # m/s cap of one term
  delta: 0.1          # mode-trigger threshold [paper]
trigger:
  sigma: 1.0          # [paper]
  gamma: 0.2          # [paper]; bound 0.5 for (17)
  c0: 0.02            # m floor (docs/MATH.md §6 deviation)
  reset_on_cruise: true
  min_interval: 0.0
pendulum:
  enabled: true
  m: 1.0
  k_g: 0.5
  max_deflection: 0.8
physics:
  actuator_tau: 0.1
  rate_hz: 100
localization:
  std_m: 0.005
  depth_std_m: 0.005
  rate_hz: 20
  q: 0.0002
camera:
  rate_hz: 20
  follow: true
  view_m: [6.0, 4.8]
  px_per_m: 120
  fix_std_m: 0.003
  depth_std_m: 0.005
