# The leaderboard of `mjchain leaderboard`: each task once (its reference, start, disturbances,
# duration), the family of instances it is drawn into (`family:`, the distributions of its
# parameters), its success criteria (`success:`), and the controllers in one roster with their
# parameters. Every instance of every task runs with every controller of the roster (and those
# `mjchain leaderboard --controller KIND` adds): the scenario `bench-<task>-<controller>-<i>`
# is the task's mapping with the instance's drawn values, `leaderboard: {task, controller}`
# and the roster entry's `controller:` block (docs/leaderboard.md).
version: 2      # the tasks' version: bumped when a task, its family or its criteria change
seed: 2026      # the public instance seed (`--seed`; `--holdout SEED` draws other instances)
instances: 50   # instances per task of the committed board (`--instances`)

# YAML anchors the tasks merge (`<<: *name`; not read otherwise): what every task's family
# shares, the start (±0.25 m, π/4 ± π/4) and, in the mujoco mode, the wheel friction (±20 %),
# the mass (±10 % of 9 kg), a latency of 0–2 ticks, pose noise (std up to 3 mm and 3 mrad)
# and its seed; and the nominal mujoco values the family draws
shared:
  start_family: &start_family
    robot.start.x: {uniform: [-1.25, -0.75]}  # m
    robot.start.y: {uniform: [-1.25, -0.75]}  # m
    robot.start.theta: {uniform: [0.0, 1.5707963267948966]}  # rad
  mujoco_family: &mujoco_family
    mujoco.friction: {uniform: [0.8, 1.2]}
    mujoco.mass: {uniform: [8.1, 9.9]}  # kg
    mujoco.latency_ticks: {integers: [0, 2]}
    mujoco.pose_noise.position: {uniform: [0.0, 0.003]}  # m
    mujoco.pose_noise.heading: {uniform: [0.0, 0.003]}  # rad
    seed: {integers: [0, 2147483647]}
  mujoco: &mujoco
    friction: 1.0
    mass: 9.0  # kg
    latency_ticks: 0
    pose_noise: {position: 0.0, heading: 0.0}

tasks:
  circle:
    description: the paper's circle (vr = 1 m/s, R = 1 m)
    duration: 30.0  # s
    control_rate: 100.0  # Hz
    seed: 0
    mujoco: *mujoco
    family:
      <<: [*start_family, *mujoco_family]
      reference.speed: {uniform: [0.7, 1.0]}  # m/s
      reference.radius: {uniform: [0.8, 1.25], either_sign: true}  # m, either direction
    success: {position: 0.25, heading: 0.1}  # tracks, rad
    robot:
      start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # (−1 m, −1 m, π/4), the paper's
    reference:
      kind: circle
      start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}  # (0, 0, −π/6)
      speed: 1.0  # m/s
      radius: 1.0  # m
    analysis:
      settle_time: 5.0  # s
      peak_threshold: 1.0
  point:
    description: the paper's point stabilization
    duration: 30.0  # s
    control_rate: 100.0  # Hz
    seed: 0
    mujoco: *mujoco
    family:
      <<: [*start_family, *mujoco_family]
      robot.start.theta: {uniform: [-0.7853981633974483, 2.356194490192345]}  # π/4 ± π/2
      reference.start.theta: {uniform: [-1.0471975511965976, 0.0]}  # the goal's heading
    success: {position: 0.1, heading: 0.1}  # tracks, rad
    robot:
      start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # (−1 m, −1 m, π/4), the paper's
    reference:
      kind: point
      start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}  # (0, 0, −π/6)
    analysis:
      settle_time: 5.0  # s
      peak_threshold: 1.0
  stop-and-go:
    description: stop-and-go (line, stop, arc, turn in place, backward line, then hold from 28 s)
    duration: 40.0  # s
    control_rate: 100.0  # Hz
    seed: 0
    mujoco: *mujoco
    family:
      <<: [*start_family, *mujoco_family]
      reference.segments.0.speed: {uniform: [0.4, 0.6]}  # m/s
      reference.segments.2.radius: {uniform: [0.8, 1.25], either_sign: true}  # m
      reference.segments.3.rate: {uniform: [0.4, 0.6], either_sign: true}  # rad/s
    success: {position: 0.1, heading: 0.1}  # tracks, rad
    robot:
      start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # (−1 m, −1 m, π/4), the paper's
    reference:
      kind: segments
      start: {x: 0.0, y: 0.0, theta: 0.0}
      segments:
        - {kind: line, speed: 0.5, duration: 8.0}
        - {kind: stop, duration: 6.0}
        - {kind: arc, speed: 0.5, radius: 1.0, duration: 6.0}    # radius > 0 counter-clockwise
        - {kind: turn, rate: 0.5, duration: 3.0}                  # in place, rad/s
        - {kind: line, speed: -0.3, duration: 5.0}                # backward
    analysis:
      settle_time: 5.0  # s
      peak_threshold: 1.0
  kidnap:
    description: a lateral kidnap of 0.2 m at 30 s on the paper's line
    duration: 45.0  # s
    control_rate: 100.0  # Hz
    seed: 0
    mujoco: *mujoco
    family:
      <<: [*start_family, *mujoco_family]
      reference.speed: {uniform: [0.7, 1.0]}  # m/s
      disturbances.0.at: {uniform: [25.0, 35.0]}  # s
      disturbances.0.dx: {uniform: [0.05, 0.15], either_sign: true}  # m
      disturbances.0.dy: {uniform: [0.1, 0.2], either_sign: true}  # m
    success: {position: 0.25, heading: 0.1}  # tracks, rad (at the end: 10–20 s after it)
    robot:
      start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # (−1 m, −1 m, π/4), the paper's
    reference:
      kind: line
      start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}  # (0, 0, −π/6)
      speed: 1.0  # m/s
    disturbances:
      - {kind: kidnap, at: 30.0, dx: 0.09999999999999999, dy: 0.17320508075688776, dtheta: 0.0}  # 0.2 m to the left of the line (heading −π/6)
    analysis:
      settle_time: 5.0  # s
      peak_threshold: 1.0
  push:
    description: an 80 N, 0.2 s lateral push at 20 s on the paper's circle (mujoco only)
    duration: 30.0  # s
    control_rate: 100.0  # Hz
    modes: [mujoco]
    seed: 0
    mujoco: *mujoco
    family:
      <<: [*start_family, *mujoco_family]
      reference.speed: {uniform: [0.7, 1.0]}  # m/s
      reference.radius: {uniform: [0.8, 1.25], either_sign: true}  # m
      disturbances.0.at: {uniform: [18.0, 22.0]}  # s
      disturbances.0.duration: {uniform: [0.15, 0.25]}  # s
      disturbances.0.force.x: {uniform: [0.0, 40.0], either_sign: true}  # N
      disturbances.0.force.y: {uniform: [60.0, 100.0], either_sign: true}  # N
    success: {position: 0.25, heading: 0.1}  # tracks, rad
    robot:
      start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # (−1 m, −1 m, π/4), the paper's
    reference:
      kind: circle
      start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}  # (0, 0, −π/6)
      speed: 1.0  # m/s
      radius: 1.0  # m
    # Why 80 N for 0.2 s: the wheels carry 70 N of the robot's 88 N weight (9 kg; the caster is
    # frictionless) at friction 1, so they hold up to about 70 N sideways. 40 N for 0.1 s stays
    # within that grip and moves Kanayama's robot only 7.7 mm (below analysis.recovered_error,
    # 0.05 m: nothing to recover from); 80 N for 0.2 s exceeds it, the wheels skid and
    # Kanayama's robot is displaced 0.27 m (peak error): a disturbance every controller has to
    # correct.
    disturbances:
      - {kind: push, at: 20.0, duration: 0.2, force: {x: 0.0, y: 80.0}}  # N, world frame, on the chassis
    analysis:
      settle_time: 5.0  # s
      peak_threshold: 1.0
  slip:
    description: a slip patch (wheel friction 0.2 from 10 to 14 s) on the paper's circle (mujoco only)
    duration: 30.0  # s
    control_rate: 100.0  # Hz
    modes: [mujoco]
    seed: 0
    mujoco: *mujoco
    family:
      <<: [*start_family, *mujoco_family]
      reference.speed: {uniform: [0.7, 1.0]}  # m/s
      reference.radius: {uniform: [0.8, 1.25], either_sign: true}  # m
      disturbances.0.start: {uniform: [8.0, 12.0]}  # s
      disturbances.0.end: {uniform: [13.0, 16.0]}  # s
      disturbances.0.friction: {uniform: [0.1, 0.3]}
    success: {position: 0.25, heading: 0.1}  # tracks, rad
    robot:
      start: {x: -1.0, y: -1.0, theta: 0.7853981633974483}  # (−1 m, −1 m, π/4), the paper's
    reference:
      kind: circle
      start: {x: 0.0, y: 0.0, theta: -0.5235987755982988}  # (0, 0, −π/6)
      speed: 1.0  # m/s
      radius: 1.0  # m
    disturbances:
      - {kind: slip, start: 10.0, end: 14.0, friction: 0.2}
    analysis:
      settle_time: 5.0  # s
      peak_threshold: 1.0

# The roster: column name → its description and `controller:` block (any registered kind or
# 'package.module:ClassName'; `mjchain controllers` lists them with their parameters).
controllers:
  k_exponential:
    description: the universal K-exponential controller (Theorem 1, paper gains)
    controller: {kind: k_exponential, k1: 0.2, k2: 2.0, k3: 1.5, epsilon: 0.5}
  practical:
    description: the universal practical controller (Theorem 2, paper gains)
    controller: {kind: practical, k1: 0.2, k2: 2.0, k3: 1.5, k4: 1.4, delta: 0.1, x2d0: 1.0}
  kanayama:
    description: Kanayama's tracking law
    controller: {kind: kanayama, kx: 1.0, ky: 4.0, ktheta: 4.0}
  polar:
    description: the polar point-stabilization law
    controller: {kind: polar, k_rho: 0.5, k_alpha: 1.5, k_beta: -0.3, reverse: true}
  switching:
    description: the switching controller (Kanayama while the reference moves, polar while it stands)
    controller:
      kind: switching
      v_switch: 0.01          # m/s; below it (and |ωr| below v_switch / 1 m) the reference counts as stopped
      tracking: {kx: 1.0, ky: 4.0, ktheta: 4.0}
      stabilization: {k_rho: 0.5, k_alpha: 1.5, k_beta: -0.3, reverse: true}
