# Section V of the paper: two ASRs and one virtual ASR in the 4 x 3.2 x 1 m tank,
# topology (18), one virtual sphere obstacle. [paper] marks values the paper gives;
# the rest is chosen here and explained in docs/SCENARIOS.md.
name: paper_pool
description: >
  The paper's pool experiment (section V): a virtual leader and two robots in the
  chain 3 -> 1 -> 2 swimming at mid-depth in the 4 x 3.2 x 1 m tank. The leader's
  path takes robot 1 past the virtual obstacle at (0, -1.3, 0) (avoidance mode)
  while robot 2 follows it in cruise mode, as in Fig. 16.
tick_hz: 20           # control tick, Hz: what reductions are measured against (docs/MATH.md §9)
settle_s: 10
planar: true          # the robots hold their depth; elevation adaptation is off
robot_defaults:
  radius: 0.15        # m [paper, table I]
  max_speed: 0.6      # m/s [paper, table I]
leader:
  id: 3               # row 3 of D in (18) [paper]
  speed: 0.15         # m/s
  start_s: 2.0
  waypoints:
    - [-0.41, 0.33, 0.0]
    - [0.75, -0.35, 0.0]
    - [0.25, 1.19, 0.0]
robots:
  - {id: 1, initial: [-1.2, 0.1, 0.0]}
  - {id: 2, initial: [-0.1, -0.4, 0.0]}
links:                # (alpha, beta, d) of section V [paper], columns of D in (18)
  - {parent: 3, child: 1, alpha: 3.8, beta: 0, d: 0.8}
  - {parent: 1, child: 2, alpha: 2.48, beta: 0, d: 0.8}
obstacles:
  - {name: virtual_sphere, type: sphere, center: [0, -1.3, 0], radius: 0.2}   # [paper]
tank:                 # the tank, centred on the swimming plane z = 0 (0.5 m below the surface)
  lo: [-2.0, -1.6, -0.5]
  hi: [2.0, 1.6, 0.5]
control:
  k: 0.5
  omega: 0.5
  feedforward: true
apf:
  eta: 0.0005         # m^3/s
  d0: 0.02            # m
  d_r: 0.25           # m: with delta = 0 this is the avoidance zone's depth
  d_sen: 1.5          # m
  f_max: 0.6          # m/s
  delta: 0.0          # [paper]
trigger:
  sigma: 1.0          # [paper]
  gamma: 0.5          # [paper]; the bound for (18) is 0.5
  c0: 0.03            # m floor above the camera's noise (docs/MATH.md §6 deviation)
  reset_on_cruise: true
  min_interval: 0.0
pendulum:
  enabled: true
  m: 1.0
  k_g: 0.5
  max_deflection: 0.8
physics:
  actuator_tau: 0.15
  rate_hz: 50
  current: {mean: [0.0, 0.0, 0.0], std: 0.005, tau: 5.0}
localization:
  std_m: 0.01
  depth_std_m: 0.01
  rate_hz: 10
  q: 0.0002
camera:
  rate_hz: 10
  follow: false
  center: [0.0, 0.0]
  view_m: [4.4, 3.6]
  px_per_m: 120
  fix_std_m: 0.003
  depth_std_m: 0.005
