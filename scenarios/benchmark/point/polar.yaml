name: bench-point-polar
description: Benchmark, the paper's point stabilization, with the polar point-stabilization law
duration: 30.0  # s
control_rate: 100.0  # Hz
benchmark: {task: point, controller: polar}
robot:
  start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # (−1 m, −1 m, π/4), the paper's
reference:
  kind: point
  start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}  # (0, 0, −π/6)
controller: {kind: polar, k_rho: 0.5, k_alpha: 1.5, k_beta: -0.3, reverse: true}
analysis:
  settle_time: 5.0  # s
  peak_threshold: 1.0
