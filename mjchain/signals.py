"""SIGINT, SIGTERM and SIGHUP (a closed terminal): the one path by which a signal stops work,
and a run folder is always left complete.

`InterruptGate` is what `mjchain.runner.execute` runs inside: a signal stops the mode that is
running (it ends ``interrupted``) and is held while the log, the summary and the run folder are
written. The orchestration of suites, leaderboards and sweeps (`mjchain.jobs`) holds one too,
for the whole of its work (``escape=False``: it never raises outside ``interruptible()``, so
its tables are always written). Gates nest: a signal an inner gate received (a run's) is handed
to the enclosing gate when the inner one ends, so the orchestration stops after that run.
`SignalRoute` is the mechanism beneath.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["InterruptGate", "RaiseInterrupt", "SignalRoute"]


class SignalRoute:
    """Within a ``with`` block, SIGINT, SIGTERM and SIGHUP (where it exists) go to
    ``self._handler``; the previous handlers are given back after. A signal whose handler was
    SIG_IGN stays ignored (e.g. under ``nohup``); outside the main thread this does nothing
    (signals are not ours to handle)."""

    SIGNALS = tuple(
        getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
    )

    def __init__(self) -> None:
        self._previous: dict[int, Any] = {}

    def _handler(self, signum, frame) -> None:  # pragma: no cover - subclasses define it
        raise NotImplementedError

    def __enter__(self):
        for sig in self.SIGNALS:
            try:
                prev = signal.getsignal(sig)
                if prev is signal.SIG_IGN:
                    continue
                signal.signal(sig, self._handler)
            except ValueError:  # not the main thread
                break
            self._previous[sig] = prev
        return self

    def __exit__(self, *exc) -> None:
        for sig, prev in self._previous.items():
            signal.signal(sig, prev if prev is not None else signal.SIG_DFL)
        self._previous.clear()


class InterruptGate(SignalRoute):
    """SIGINT/SIGTERM/SIGHUP that arrive while a run is being written are deferred, not fatal.

    Within the ``with`` block the signals raise `KeyboardInterrupt` only inside
    ``interruptible()`` (where a mode runs; modes turn it into status ``interrupted``). Elsewhere
    (logging, summary, finalization) the first signal is remembered in ``pending`` and the next
    ``interruptible()`` raises at once; with ``escape`` a second one while pending raises (an
    escape hatch), without it further signals are only remembered.

    ``received`` is the first signal the gate saw, raised or held. When the block ends it is
    handed to the gate the block runs in, if any (as its ``pending``).
    """

    def __init__(self, escape: bool = True) -> None:
        super().__init__()
        self.escape = escape
        self.pending: int | None = None
        self.received: int | None = None
        self._live = False

    def _handler(self, signum, frame) -> None:
        self.received = self.received or signum
        if self._live or (self.escape and self.pending is not None):
            raise KeyboardInterrupt(f"signal {signum}")
        self.pending = self.pending or signum

    def __exit__(self, *exc) -> None:
        outer = {getattr(h, "__self__", None) for h in self._previous.values()}
        super().__exit__(*exc)
        for gate in outer:
            if isinstance(gate, InterruptGate) and self.received is not None:
                gate.received = gate.received or self.received
                gate.pending = gate.pending or self.received

    @contextmanager
    def interruptible(self) -> Iterator[None]:
        """Signals raise `KeyboardInterrupt` in this block (at once if one is pending)."""
        if self.pending is not None:
            raise KeyboardInterrupt(f"signal {self.pending} (received while writing)")
        self._live = True
        try:
            yield
        finally:
            self._live = False


class RaiseInterrupt(SignalRoute):
    """Within the block, SIGTERM and SIGHUP raise `KeyboardInterrupt` wherever they arrive, as
    Python's own SIGINT does: a command's work outside every gate ends as Ctrl-C ends it (exit
    130), not by the signal's default action. The gates within take them over."""

    SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))

    def _handler(self, signum, frame) -> None:
        raise KeyboardInterrupt(f"signal {signum}")
