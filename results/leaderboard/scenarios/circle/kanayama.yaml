name: bench-circle-kanayama
description: Leaderboard, the paper's circle (vr = 1 m/s, R = 1 m), with Kanayama's
  tracking law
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
analysis:
  settle_time: 5.0
  peak_threshold: 1.0
leaderboard:
  task: circle
  controller: kanayama
controller:
  kind: kanayama
  kx: 1.0
  ky: 4.0
  ktheta: 4.0
