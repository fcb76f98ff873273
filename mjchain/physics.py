"""The batch physics step: many robots stepped together behind one interface, `Physics`.

`make_physics` gives the engine of the batched ``mujoco`` mode (`mjchain.batch`): MuJoCo's own
`mujoco.batch.Batch`, each run on its own model, from its whole integration state, so that a
batched run is its single run bit for bit. A GPU backend (MuJoCo Warp) would be another
`Physics` returned here; nothing else changes.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

__all__ = [
    "BatchPhysics",
    "Physics",
    "collect_warnings",
    "make_physics",
    "route_warnings",
    "state_spec",
]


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
    import mujoco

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


def state_spec() -> int:
    """The MuJoCo state a batch starts from: ``mjSTATE_INTEGRATION`` (all a step reads)."""
    import mujoco

    return int(mujoco.mjtState.mjSTATE_INTEGRATION)


class BatchPhysics(Physics):
    """MuJoCo's own `mujoco.batch.Batch`: one batch of every run, each on its own model
    (``set_models``), its whole ``mjSTATE_INTEGRATION`` state written at the start
    (``Batch.state``: the state a step reads, so that the run is its single run bit for bit),
    ``ctrl`` and the state bound as live (runs × …) arrays, ``step(ids, nstep)`` on
    ``nthread`` threads over the runs still going (an MjData per thread, not per run: the
    state rows are all a step needs). A run is unstable when MuJoCo counted one of
    `mjchain.modes.mujoco_mode.INSTABILITY_WARNINGS` (bad qpos, qvel, qacc) in it
    (``Batch.warning``; MuJoCo then reset its state), as the single mujoco mode reads them."""

    def __init__(self, models, states: np.ndarray, nstep: int, nthread: int) -> None:
        import mujoco
        import mujoco.batch

        self.models, self.nstep = list(models), nstep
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
        from .modes.mujoco_mode import INSTABILITY_WARNINGS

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


def make_physics(models, states: np.ndarray, nstep: int, nthread: int) -> Physics:
    """The batch's physics: robots on ``models`` (one per run, `mujoco.MjModel` of one layout)
    starting from ``states`` (runs × ``mjSTATE_INTEGRATION``), on ``nthread``
    threads."""
    return BatchPhysics(models, states, nstep, nthread)
