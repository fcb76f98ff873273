"""MuJoCo as the digital modes step it: what the single and batched mujoco modes share (the
command delay `CommandDelay`, the pose-noise stream `NOISE_STREAM`, the instability warnings,
`collect_warnings`), and many robots stepped together behind one interface, `Physics`.

`make_physics` gives the engine of the batched ``mujoco`` mode (`mjchain.batch`): MuJoCo's own
`mujoco.batch.Batch`, each run on its own model, from its whole integration state, so that a
batched run is its single run bit for bit. A GPU backend (MuJoCo Warp) would be another
`Physics` returned here; nothing else changes.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco
import numpy as np

__all__ = [
    "INSTABILITY_WARNINGS",
    "NOISE_STREAM",
    "BatchPhysics",
    "CommandDelay",
    "Physics",
    "collect_warnings",
    "make_physics",
    "route_warnings",
    "state_spec",
]

NOISE_STREAM = 1  # the pose-noise generator is default_rng([seed, NOISE_STREAM])
# the MuJoCo warnings that end a run as unstable (MuJoCo resets the state when it raises them),
# read from the robot's MjData by the single mode, from `mujoco.batch.Batch.warning` by the batch
INSTABILITY_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)


class CommandDelay:
    """The wheel commands delayed by ``ticks`` control ticks (``latency_ticks``; zero until
    the first arrives): ``delay(command)`` returns the command sent ``ticks`` ticks before. A
    command is a pair of floats (a single run, ``ticks`` an int) or an (n, 2) array over the
    runs of a batch, ``ticks`` then an int or each run's own (an int array), whose `keep`
    drops the rows of the runs that stopped. The one queue of both."""

    __slots__ = ("depth", "queue")

    def __init__(self, ticks, zero) -> None:
        depth = np.asarray(ticks, dtype=np.int64)
        most = int(depth.max()) if depth.size else 0
        # one depth for every run: the plain queue; else each run's row from its own depth
        self.depth = None if depth.ndim == 0 or (depth == most).all() else most - depth
        self.queue = deque([zero] * most)

    def __call__(self, command):
        queue = self.queue
        if not queue:
            return command
        queue.append(command)
        if self.depth is None:
            return queue.popleft()
        out = np.stack(queue)[self.depth, np.arange(len(self.depth))]
        queue.popleft()
        return out

    def keep(self, rows) -> None:
        """Keep the runs ``rows`` (an index array) of each queued batch command."""
        self.queue = deque(c[rows] for c in self.queue)
        if self.depth is not None:
            self.depth = self.depth[rows]


def _log_warning(message: str) -> None:
    import logging

    logging.getLogger("mjchain.mujoco").warning("MuJoCo: %s", message.strip())


def route_warnings() -> None:
    """MuJoCo's warnings outside `collect_warnings` (a model's compile, a render, a check's
    steps) go to the ``mjchain.mujoco`` logger (stderr by default), never to the
    ``MUJOCO_LOG.TXT`` MuJoCo's own handler appends to in the working folder. Installed when
    `mjchain.robot` is imported (every path of mjchain to MuJoCo)."""
    import mujoco

    mujoco.set_mju_user_warning(_log_warning)


@contextmanager
def collect_warnings() -> Iterator[list[str]]:
    """MuJoCo's warning messages collected in a list for the duration, for a single run and a
    batch alike: MuJoCo's default handler would append them to ``MUJOCO_LOG.TXT`` in the
    working folder. The handler is MuJoCo's one process-wide callback; a `mujoco.batch.Batch`
    takes the one installed when it is made (measured), so a batch is made inside."""
    messages: list[str] = []
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(_log_warning)


class Physics:
    """A batch of robots stepped together: ``qpos`` (runs × nq, m and quaternions), ``qvel``
    (runs × nv) and ``unstable`` (runs, bool: MuJoCo found the state unstable and reset it)
    after each ``step(ctrl)`` with ``ctrl`` (runs × nu, rad/s) held over ``nstep`` physics
    steps, over the runs still going (`keep`)."""

    qpos: np.ndarray
    qvel: np.ndarray
    unstable: np.ndarray

    def step(self, ctrl: np.ndarray) -> None:
        raise NotImplementedError

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the runs ``rows`` (indices into the current runs)."""
        raise NotImplementedError

    def close(self) -> None:
        pass

    def run(self, i: int):
        """Run ``i``'s robot (an index into the runs as made) as the disturbances' plant
        events act on one (`mjchain.disturbances.Schedule.fire_mujoco`): ``displace``,
        ``push``, ``wheel_friction``, ``set_wheel_friction``, as `mjchain.robot.DiffDriveRobot`
        has them."""
        raise NotImplementedError


def state_spec() -> int:
    """The MuJoCo state a batch starts from: ``mjSTATE_INTEGRATION`` (all a step reads)."""
    return int(mujoco.mjtState.mjSTATE_INTEGRATION)


class BatchPhysics(Physics):
    """MuJoCo's own `mujoco.batch.Batch`: one batch of every run, each on its own model
    (``set_models``), its whole ``mjSTATE_INTEGRATION`` state written at the start
    (``Batch.state``: the state a step reads, so that the run is its single run bit for bit),
    ``ctrl`` and the state bound as live (runs × …) arrays, ``step(ids, nstep)`` on
    ``nthread`` threads over the runs still going (an MjData per thread, not per run: the
    state rows are all a step needs). A run is unstable when MuJoCo counted one of
    `INSTABILITY_WARNINGS` (bad qpos, qvel, qacc) in it
    (``Batch.warning``; MuJoCo then reset its state), as the single mujoco mode reads them."""

    def __init__(
        self, models, states: np.ndarray, nstep: int, nthread: int, robots=None, of=None
    ) -> None:
        import mujoco.batch

        self.models, self.nstep = list(models), nstep
        # the robots the models are of (`mjchain.robot.DiffDriveRobot`, one per distinct model)
        # and the robot of each run (indices into them): the disturbances' plant events
        self.robots, self.of = list(robots or ()), np.asarray(of if of is not None else ())
        b = mujoco.batch.Batch(self.models[0], len(self.models), max(1, nthread))
        b.set_models(self.models)
        if states.shape != b.state.shape:
            raise ValueError(
                f"states must be (runs, mjSTATE_INTEGRATION size) = {b.state.shape}, "
                f"got {states.shape}"
            )
        b.state[:] = states
        b.forward()
        self.batch = b
        self._qpos, self._qvel, self._ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._bad = [int(w) for w in INSTABILITY_WARNINGS]
        self.ids: np.ndarray | None = None  # the runs still going (None: all of them)
        self._read()

    def _read(self) -> None:
        ids = self.ids
        if ids is None:
            self.qpos, self.qvel = self._qpos, self._qvel
            counts = self.batch.warning[:, self._bad, 1]
        else:
            self.qpos, self.qvel = self._qpos[ids], self._qvel[ids]
            counts = self.batch.warning[ids][:, self._bad, 1]
        self.unstable = counts.any(axis=1)

    def step(self, ctrl: np.ndarray) -> None:
        if self.ids is None:
            self._ctrl[:] = ctrl
        else:
            self._ctrl[self.ids] = ctrl
        self.batch.step(self.ids, nstep=self.nstep)
        self._read()

    def keep(self, rows: np.ndarray) -> None:
        self.ids = rows if self.ids is None else self.ids[rows]
        self._read()

    def run(self, i: int) -> _Run:
        return _Run(self, i)


class _Run:
    """One run of a `BatchPhysics` as a disturbance's plant (`Physics.run`): its state rows
    moved as `DiffDriveRobot.displace` moves one, its chassis force, its model's wheels'
    friction (a run with a slip has a model of its own: `mjchain.plants`)."""

    __slots__ = ("i", "phys", "robot")

    def __init__(self, phys: BatchPhysics, i: int) -> None:
        self.phys, self.i = phys, i
        self.robot = phys.robots[phys.of[i]]

    def displace(self, dx: float, dy: float, dtheta: float = 0.0) -> None:
        p, i = self.phys, self.i
        self.robot.displace_state(p._qpos[i], p._qvel[i], dx, dy, dtheta)
        p.batch.forward(np.array([i]))
        p._read()

    def push(self, fx: float, fy: float) -> None:
        self.phys.batch.bind("xfrc_applied")[self.i, self.robot.chassis, 0:3] = (fx, fy, 0.0)

    @property
    def wheel_friction(self) -> tuple[float, float]:
        return self.robot.wheel_friction

    def set_wheel_friction(self, left: float, right: float) -> None:
        self.robot.set_wheel_friction(left, right)
        self.phys.batch.set_models(self.phys.models)


def make_physics(
    models, states: np.ndarray, nstep: int, nthread: int, robots=None, of=None
) -> Physics:
    """The batch's physics: robots on ``models`` (one per run, `mujoco.MjModel` of one layout)
    starting from ``states`` (runs × ``mjSTATE_INTEGRATION``), on ``nthread`` threads;
    ``robots`` the distinct robots of the models, ``of`` each run's (index into them)."""
    return BatchPhysics(models, states, nstep, nthread, robots, of)
