"""Progress of long CLI runs (accuracy studies, branch enumeration, sweeps) on stderr: a tqdm bar
on a terminal, else one log line per `every_s` seconds (and the first and last), so a batch job's
log shows where it is.  `Progress(total, what)`; `update(text)` after each item; `close()`.
"""
from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    def __init__(self, total: int | None, what: str, unit: str = "step", every_s: float = 10.0, stream=None,
                 tty: bool | None = None):
        self.total, self.what, self.unit, self.every_s = total, what, unit, every_s
        self.stream = stream if stream is not None else sys.stderr
        self.n, self.t0, self.last = 0, time.perf_counter(), -float("inf")
        self.bar = None
        if tty if tty is not None else self.stream.isatty():
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, file=self.stream, unit=unit, desc=what, dynamic_ncols=True)
            except ImportError:
                self.bar = None

    def update(self, text: str = "") -> None:
        self.n += 1
        if self.bar is not None:
            self.bar.update(1)
            if text:
                self.bar.set_postfix_str(text)
            return
        now = time.perf_counter()
        self.text = text
        if self.n == 1 or now - self.last >= self.every_s or (self.total and self.n == self.total):
            self._line(now)

    def _line(self, now: float) -> None:
        self.last, self.printed = now, self.n
        of = f"/{self.total}" if self.total and self.n <= self.total else ""
        print(f"birod: {self.what}: {self.unit} {self.n}{of} ({now - self.t0:.1f} s)"
              f"{': ' + self.text if self.text else ''}", file=self.stream, flush=True)

    def close(self) -> None:
        """Close the bar, or print the last item's line if it was not printed."""
        if self.bar is not None:
            self.bar.close()
        elif self.n and getattr(self, "printed", 0) != self.n:
            self._line(time.perf_counter())
