"""Import a module on a background thread while the caller's thread runs the Rust kernels.

The kernels release the GIL (``corofsi-py``), so a module that is needed only after a march — matplotlib,
through :mod:`corofsi.plots`, for the figures drawn at the end — can be imported on the other core while
the march runs, instead of after it::

    with Prefetch("corofsi.plots") as plots:  # starts importing now
        ...                                   # the march: Rust steps, the GIL mostly free
        plots.wait()                          # joined; then import it as usual
        from corofsi.plots import new_figure

The prefetch only warms ``sys.modules``: it never hands a module over. ``wait`` joins the thread, and the
caller imports the module as usual, so an import that failed in the background fails again there, in the
caller's thread, with its own traceback (the background thread swallows its exception, so nothing is
printed twice). An import the caller starts while the prefetch is still running waits on Python's
per-module import lock, so forgetting ``wait`` is not an error either. The thread is a daemon: a run
that stops early (an error, Ctrl-C) never waits for it.

While the prefetch runs, the GIL switch interval is lowered (:data:`SWITCH_INTERVAL_S`), so that the
caller's thread gets the GIL back within half a millisecond of a kernel returning instead of Python's
default 5 ms, which is most of a small lattice's step; ``wait`` restores it, and so does leaving the
``with`` block for any reason (without waiting for the thread when an exception leaves it).
"""

from __future__ import annotations

import importlib
import sys
import threading
from types import TracebackType

__all__ = ["SWITCH_INTERVAL_S", "Prefetch"]

SWITCH_INTERVAL_S = 5e-4
"""The GIL switch interval while a prefetch runs, s (Python's default: 5e-3)."""


class Prefetch:
    """Import ``module`` on a daemon thread from now on (nothing when it is imported already, or when
    not ``enabled``)."""

    def __init__(self, module: str, *, enabled: bool = True) -> None:
        self.module = module
        self._thread: threading.Thread | None = None
        self._switch_interval: tuple[float, float] | None = None  # (the caller's, ours)
        if not enabled or module in sys.modules:
            return
        before = sys.getswitchinterval()
        self._switch_interval = (before, min(before, SWITCH_INTERVAL_S))
        sys.setswitchinterval(self._switch_interval[1])
        self._thread = threading.Thread(target=self._run, name=f"prefetch {module}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            importlib.import_module(self.module)
        except BaseException:  # noqa: BLE001 - the caller's own import raises it again, in its thread
            pass

    def wait(self) -> None:
        """Wait for the import to finish (successfully or not) and restore the GIL switch interval;
        idempotent."""
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        self._restore_switch_interval()

    def _restore_switch_interval(self) -> None:
        # only when nobody changed it since (another prefetch, the caller)
        if self._switch_interval is not None:
            before, ours = self._switch_interval
            if abs(sys.getswitchinterval() - ours) < 1e-9:
                sys.setswitchinterval(before)
            self._switch_interval = None

    def __enter__(self) -> Prefetch:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.wait()
        else:
            self._restore_switch_interval()
