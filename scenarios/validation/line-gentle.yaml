name: validation-line-gentle
description: >-
  Physics-vs-kinematics validation on a line: small errors, commands well inside the robot's
  limits (no saturation, |v| < 0.4 m/s, |omega| < 0.5 rad/s), so the mujoco run must track the
  sampled run closely (docs/mujoco_validation.md)
duration: 30.0  # s
control_rate: 100.0  # Hz
robot:
  # 0.6 m ahead on the path, 5 cm to its left, heading 0.1 rad off. The along-track error is
  # matched to x2d(0): e2(0) = x2e(0) - x2d(0) ~ 0.1 m, so v(0) ~ 0 (the robot starts at rest).
  start: {x: 0.6, y: 0.05, theta: 0.1}
reference:
  kind: line  # through the origin, so x3r = 0 all along
  start: {x: 0.0, y: 0.0, theta: 0.0}
  speed: 0.3  # m/s
controller:
  kind: exponential
  k1: 0.2  # the paper's gains: k2 > 2 k1 > 0, k3 > k1
  k2: 2.0
  k3: 1.5
  x2d0: 0.5
analysis:
  settle_time: 5.0  # s
  peak_threshold: 1.0
