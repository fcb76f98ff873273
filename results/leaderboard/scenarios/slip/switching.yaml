name: bench-slip-switching
description: Leaderboard, a slip patch (wheel friction 0.2 from 10 to 14 s) on the
  paper's circle (mujoco only), with the switching controller (Kanayama while the
  reference moves, polar while it stands)
duration: 30.0
control_rate: 100.0
robot:
  start:
    x: -1.0
    y: -1.0
    theta: 0.7853981633974483
reference:
  kind: circle
  start:
    x: 0.0
    y: 0.0
    theta: -0.5235987755982988
  speed: 1.0
  radius: 1.0
disturbances:
- kind: slip
  start: 10.0
  end: 14.0
  friction: 0.2
analysis:
  settle_time: 5.0
  peak_threshold: 1.0
leaderboard:
  task: slip
  controller: switching
controller:
  kind: switching
  v_switch: 0.01
  tracking:
    kx: 1.0
    ky: 4.0
    ktheta: 4.0
  stabilization:
    k_rho: 0.5
    k_alpha: 1.5
    k_beta: -0.3
    reverse: true
