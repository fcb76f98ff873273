name: bench-slip-polar
description: Leaderboard, a slip patch (wheel friction 0.2 from 10 to 14 s) on the
  paper's circle (mujoco only), with the polar point-stabilization law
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
  controller: polar
controller:
  kind: polar
  k_rho: 0.5
  k_alpha: 1.5
  k_beta: -0.3
  reverse: true
