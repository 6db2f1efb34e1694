"""Ctrl-C or SIGTERM during a run: finish the step under way, then stop with the results so far.

A KeyboardInterrupt raised wherever Python happens to be lands, most of the time, inside an FMU's
doStep (our slaves run Python in this process): the FMU then reports fmi2Error and the master
could take the interrupt for a failed or rejected step (and, for a rejected one, halve the step
and go on). So while a run steps, the first Ctrl-C only *requests* a stop, which the master
honours between steps (status "interrupted", time series and checkpoint kept); a second Ctrl-C
raises KeyboardInterrupt at once. SIGTERM (``kill PID``, a batch system's time limit) is taken
the same way, so a killed run also writes its summary.json and time series.

The handlers are installed only in the main thread and only over the default ones (Python's
KeyboardInterrupt for SIGINT, termination for SIGTERM), so a host that handles these signals
itself (a Dask worker, a test harness) keeps its handlers.
"""
from __future__ import annotations

import signal
import sys
import threading


#: the signals taken as a stop request, with the default handler each may replace
_DEFAULTS = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}


class StopRequest:
    """Context manager: ``requested`` turns True at the first Ctrl-C or SIGTERM inside the ``with`` block."""

    def __init__(self, what: str = "the run"):
        self.what = what
        self.requested = False
        self._previous: dict = {}

    def __enter__(self) -> "StopRequest":
        if threading.current_thread() is threading.main_thread():
            for sig, default in _DEFAULTS.items():
                if signal.getsignal(sig) is default:
                    self._previous[sig] = signal.signal(sig, self._on_signal)
        return self

    def __exit__(self, *exc) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        self._previous = {}

    def _on_signal(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
        print(f"\n{name}: {self.what} stops after the step under way and keeps its results "
              f"(Ctrl-C again stops at once)", file=sys.stderr, flush=True)
