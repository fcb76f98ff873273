name: validation-circle-gentle
description: >-
  Physics-vs-kinematics validation on a circle: small errors, commands well inside the robot's
  limits (no saturation, |v| < 0.4 m/s, |omega| < 0.4 rad/s), so the mujoco run must track the
  sampled run closely (docs/mujoco_validation.md)
duration: 30.0  # s
control_rate: 100.0  # Hz
robot:
  # 0.24 m ahead on the path, 5 cm to its left, heading 0.05 rad off. The along-track error is
  # matched to x2d(0): e2(0) = x2e(0) - x2d(0) ~ 0.14 m, so v(0) ~ 0 (the robot starts at rest).
  start: {x: 0.24, y: 0.05, theta: 0.05}
reference:
  kind: circle
  start: {x: 0.0, y: 0.0, theta: 0.0}
  speed: 0.3  # m/s
  radius: 2.0  # m, counter-clockwise: omega_r = 0.15 rad/s
controller:
  kind: practical  # K = k4 > 0 bounds the oscillator rate: no peaking on any horizon
  k1: 0.2
  k2: 2.0
  k3: 1.5
  k4: 0.1
  delta: 0.1  # k4 <= (2 k3 - k1) delta / k1 = 1.4
  x2d0: 0.1
analysis:
  settle_time: 5.0  # s
  peak_threshold: 1.0
