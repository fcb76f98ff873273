name: bench-point-kanayama
description: Leaderboard, the paper's point stabilization, with Kanayama's tracking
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
  controller: kanayama
controller:
  kind: kanayama
  kx: 1.0
  ky: 4.0
  ktheta: 4.0
