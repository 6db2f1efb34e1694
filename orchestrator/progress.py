"""Progress of one run: a tqdm bar on a terminal, a periodic log line anywhere else.

A run started under nohup, in CI or by a batch system has no terminal, and tqdm then stays
silent for the whole run (tens of minutes for a head slap). There one line per ``every_s``
seconds says where the run is and how hard the coupling works:

    case II: t = 1.2340 ms (1234/5000 steps, 25 %), 4.1 passes/step and 2 halved steps since the
    last line, min clearance 8.1 nm, 3.2 min elapsed
"""
from __future__ import annotations

import sys
import time

from tqdm import tqdm


class RunProgress:
    def __init__(self, name: str, total: int, initial: int, enabled: bool = True, every_s: float = 60.0,
                 stream=None, position: int = 0):
        self.stream = stream if stream is not None else sys.stderr
        self.name, self.total, self.every_s = name, total, every_s
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.bar = tqdm(total=total, initial=initial, desc=f"case {name}", unit="step", file=self.stream,
                        disable=not (enabled and tty), leave=False, mininterval=0.5,
                        position=position)   # the bar's terminal line, when runs go side by side
        self.log = enabled and not tty
        self._started = self._last = time.perf_counter()
        self._passes = self._steps = self._halved = 0

    def __enter__(self) -> "RunProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.bar.close()

    def update(self, step: int, t: float, passes: int, substeps: int, min_clearance: float) -> None:
        """After communication step ``step`` (1-based) ending at ``t`` (s)."""
        self.bar.update()
        if not self.log:
            return
        self._passes += passes
        self._steps += 1
        self._halved += substeps > 1
        now = time.perf_counter()
        if now - self._last < self.every_s and step < self.total:
            return
        print(f"case {self.name}: t = {t * 1e3:.4f} ms ({step}/{self.total} steps, {100 * step / self.total:.0f} %), "
              f"{self._passes / self._steps:.1f} passes/step and {self._halved} halved steps since the last line, "
              f"min clearance {min_clearance * 1e9:.3g} nm, {(now - self._started) / 60:.1f} min elapsed",
              file=self.stream, flush=True)
        self._last = now
        self._passes = self._steps = self._halved = 0
