name: bench-point-polar
description: Leaderboard, the paper's point stabilization, with the polar point-stabilization
  law
duration: 30.0
control_rate: 100.0
robot:
  start:
    x: -1.0
    y: -1.0
    theta: 0.7853981633974483
reference:
  kind: point
  start:
    x: 0.0
    y: 0.0
    theta: -0.5235987755982988
analysis:
  settle_time: 5.0
  peak_threshold: 1.0
leaderboard:
  task: point
  controller: polar
controller:
  kind: polar
  k_rho: 0.5
  k_alpha: 1.5
  k_beta: -0.3
  reverse: true
