name: bench-push-polar
description: Benchmark, an 80 N, 0.2 s lateral push at 20 s on the paper's circle (mujoco only), with the polar point-stabilization law
duration: 30.0  # s
control_rate: 100.0  # Hz
benchmark: {task: push, controller: polar}
robot:
  start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # (−1 m, −1 m, π/4), the paper's
reference:
  kind: circle
  start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}  # (0, 0, −π/6)
  speed: 1.0  # m/s
  radius: 1.0  # m
controller: {kind: polar, k_rho: 0.5, k_alpha: 1.5, k_beta: -0.3, reverse: true}
# Why 80 N for 0.2 s: the wheels carry 70 N of the robot's 88 N weight (9 kg; the caster is
# frictionless) at friction 1, so they hold up to about 70 N sideways. 40 N for 0.1 s stays within
# that grip and moves Kanayama's robot only 7.7 mm (below analysis.recovered_error, 0.05 m:
# nothing to recover from); 80 N for 0.2 s exceeds it, the wheels skid and Kanayama's robot is
# displaced 0.27 m (peak error): a disturbance every controller has to correct.
disturbances:
  - {kind: push, at: 20.0, duration: 0.2, force: {x: 0.0, y: 80.0}}  # N, world frame, on the chassis
analysis:
  settle_time: 5.0  # s
  peak_threshold: 1.0
