name: bench-kidnap-k-exponential
description: Leaderboard, a lateral kidnap of 0.2 m at 30 s on the paper's line, with
  the universal K-exponential controller (Theorem 1, paper gains)
duration: 45.0
control_rate: 100.0
robot:
  start:
    x: -1.0
    y: -1.0
    theta: 0.7853981633974483
reference:
  kind: line
  start:
    x: 0.0
    y: 0.0
    theta: -0.5235987755982988
  speed: 1.0
disturbances:
- kind: kidnap
  at: 30.0
  dx: 0.09999999999999999
  dy: 0.17320508075688776
  dtheta: 0.0
analysis:
  settle_time: 5.0
  peak_threshold: 1.0
leaderboard:
  task: kidnap
  controller: k_exponential
controller:
  kind: k_exponential
  k1: 0.2
  k2: 2.0
  k3: 1.5
  epsilon: 0.5
