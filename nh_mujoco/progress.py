"""Progress of long commands on stderr: a tqdm bar on a terminal, a plain line every few seconds
elsewhere (logs, CI, ``2> file``), so that a long sweep or render always says how far it is.

    with Progress(total=500, desc="friction", unit="run") as p:
        for chunk in chunks:
            ...
            p.update(len(chunk))
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import IO, Any, Callable

LINE_EVERY = 5.0
"""Seconds between two progress lines when stderr is not a terminal."""


class Progress:
    """``update(n)`` as work is done; ``close()`` (or leave the ``with`` block) at the end.

    ``enabled=False`` prints nothing; ``initial``: work already done (a resumed sweep)."""

    def __init__(self, total: int, desc: str, unit: str, *, enabled: bool = True, initial: int = 0,
                 stream: IO[str] | None = None, every: float = LINE_EVERY):
        self.total, self.desc, self.unit, self.done = int(total), desc, unit, int(initial)
        self.stream = sys.stderr if stream is None else stream
        self.enabled, self.every = enabled, every
        self.t0 = self.last = time.perf_counter()
        self.initial = self.done
        self._bar: Any = None
        if enabled and self.stream.isatty():
            from tqdm import tqdm
            self._bar = tqdm(total=self.total, initial=self.done, unit=unit, desc=desc, file=self.stream,
                             dynamic_ncols=True, smoothing=0.05)

    def update(self, n: int = 1) -> None:
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
            return
        now = time.perf_counter()
        if self.enabled and now - self.last >= self.every:
            self.last = now
            self._line(now)

    def _line(self, now: float) -> None:
        elapsed = now - self.t0
        rate = (self.done - self.initial) / elapsed if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = f", about {left / rate:.0f} s left" if rate > 0 and left > 0 else ""
        pct = 100.0 * self.done / self.total if self.total else 100.0
        print(f"{self.desc}: {self.done}/{self.total} {self.unit}s ({pct:.0f} %) after {elapsed:.0f} s, "
              f"{rate:.3g} {self.unit}s/s{eta}", file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self.enabled and self.done > self.initial:
            self._line(time.perf_counter())

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


PERIOD_BLOCK = 1000
"""The simulators report progress every this many control periods (``progress(PERIOD_BLOCK)``)."""

PeriodCallback = Callable[[int], None]
"""``progress(n)``: ``n`` more control periods done (a :meth:`Progress.update`)."""


class Ticker:
    """A message line on stderr at most every ``every`` seconds, terminal or not (``tick(msg)``): the
    progress of a long script whose work has no count (benchmarks)."""

    def __init__(self, every: float = LINE_EVERY, stream: IO[str] | None = None):
        self.every, self.stream = every, stream
        self.t0, self.last = time.perf_counter(), -float("inf")

    def __call__(self, msg: str) -> None:
        now = time.perf_counter()
        if now - self.last >= self.every:
            self.last = now
            print(f"[{now - self.t0:5.0f} s] {msg}", file=self.stream or sys.stderr, flush=True)
