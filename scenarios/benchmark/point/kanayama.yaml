name: bench-point-kanayama
description: Benchmark, the paper's point stabilization, with Kanayama's tracking law
duration: 30.0  # s
control_rate: 100.0  # Hz
benchmark: {task: point, controller: kanayama}
robot:
  start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # (−1 m, −1 m, π/4), the paper's
reference:
  kind: point
  start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}  # (0, 0, −π/6)
controller: {kind: kanayama, kx: 1.0, ky: 4.0, ktheta: 4.0}
analysis:
  settle_time: 5.0  # s
  peak_threshold: 1.0
