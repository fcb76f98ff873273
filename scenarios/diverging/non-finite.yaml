name: diverging-non-finite
description: >-
  Provably diverging with the runaway check off (diverge_error null): k1 < 0 breaks Theorem 1,
  the controls overflow to infinity and the digital modes end 'diverged' on a non-finite
  command (its row logged); the ideal solver runs out of work ('stalled').
duration: 20.0  # s
control_rate: 100.0  # Hz
modes: [ideal, sampled, mujoco]
seed: 0
allow_unproven_gains: true
robot:
  start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}
reference:
  kind: line
  start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}
  speed: 1.0  # m/s
controller:
  kind: k_exponential
  k1: -60.0
  k2: 2.0
  k3: 1.5
  epsilon: 0.5
analysis:
  settle_time: 0.0  # s
  peak_threshold: 1.0
  diverge_error: null  # no runaway check: let the numbers overflow
ideal:
  max_evaluations: 20000
