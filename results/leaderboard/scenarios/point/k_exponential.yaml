name: bench-point-k-exponential
description: Leaderboard, the paper's point stabilization, with the universal K-exponential
  controller (Theorem 1, paper gains)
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
  controller: k_exponential
controller:
  kind: k_exponential
  k1: 0.2
  k2: 2.0
  k3: 1.5
  epsilon: 0.5
