"""SIGINT and SIGTERM while a run is written: a run folder is always left complete.

`InterruptGate` is what `mjchain.runner.execute` runs inside: a signal stops the mode that is
running (it ends ``interrupted``) and is held while the log, the summary and the run folder are
written. `SignalRoute` is the mechanism both it and the suite (`mjchain.suite`) use.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["InterruptGate", "SignalRoute"]


class SignalRoute:
    """Within a ``with`` block, SIGINT and SIGTERM go to ``self._handler``; the previous handlers
    are given back after. A signal whose handler was SIG_IGN stays ignored (e.g. under
    ``nohup``); outside the main thread this does nothing (signals are not ours to handle)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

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
    """SIGINT/SIGTERM that arrive while a run is being written are deferred, not fatal.

    Within the ``with`` block the two signals raise `KeyboardInterrupt` only inside
    ``interruptible()`` (where a mode runs; modes turn it into status ``interrupted``). Elsewhere
    (logging, summary, finalization) the first signal is remembered in ``pending`` and the next
    ``interruptible()`` raises at once; a second one while pending raises (an escape hatch).
    """

    def __init__(self) -> None:
        super().__init__()
        self.pending: int | None = None
        self._live = False

    def _handler(self, signum, frame) -> None:
        if self._live or self.pending is not None:
            raise KeyboardInterrupt(f"signal {signum}")
        self.pending = signum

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
