name: diverging-unproven-gains
description: >-
  Provably diverging: k1 < 0 breaks Theorem 1's 2 k1 > 0, so V(t) = V(0) e^(−2 k1 t) grows
  (ideal kinematics) and the robot runs away from the line; every mode must end 'diverged'.
duration: 12.0  # s
control_rate: 100.0  # Hz
seed: 0
allow_unproven_gains: true
robot:
  start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # the paper's (−1 m, −1 m, π/4)
reference:
  kind: line
  start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}  # (0, 0, −π/6)
  speed: 1.0  # m/s
controller:
  kind: k_exponential
  k1: -60.0  # V grows like e^(120 t)
  k2: 2.0
  k3: 1.5
  epsilon: 0.5
analysis:
  settle_time: 0.0  # s
  peak_threshold: 1.0
  diverge_error: 10.0  # m: runaway beyond max(10 × 1.414 m, 10 m) = 14.1 m
ideal:
  max_evaluations: 20000  # the solver only chases the blow-up; the runaway comes first
