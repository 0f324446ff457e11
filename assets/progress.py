"""Progress lines for a run log: done/total, rate and time left, every few percent of a long step.

Dagster-free: the caller passes any ``log(str)`` callable (an asset passes ``context.log.info``), so the plain
functions that do the work stay testable. tqdm bars stay for terminals; these lines are for the run log.
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Callable, Iterator

Log = Callable[[str], None]


def duration(seconds: float) -> str:
    """``75`` -> ``1m15s``; ``4000`` -> ``1h06m``."""
    s = int(round(max(seconds, 0.0)))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


def eta(done: float, total: float, elapsed: float) -> str:
    """Elapsed time and the linear estimate of the time left."""
    left = elapsed / done * (total - done) if done else float("nan")
    return f"elapsed {duration(elapsed)}, ETA {duration(left) if done else '?'}"


class ProgressLog:
    """Calls ``log`` each time another ``every`` fraction of ``total`` items is done (and at the end)."""

    def __init__(self, total: int, label: str, log: Log | None, every: float = 0.1, unit: str = "items") -> None:
        self.total, self.label, self.log, self.unit = total, label, log, unit
        self.step = max(1, -(-total // round(1 / every)))     # ceil: the last step lands on the total
        self.done = 0
        self._next = self.step
        self._t0 = time.perf_counter()

    def advance(self, n: int = 1) -> None:
        """Count ``n`` more items done."""
        self.done += n
        if self.log is None or (self.done < self._next and self.done < self.total):
            return
        while self._next <= self.done:
            self._next += self.step
        elapsed = time.perf_counter() - self._t0
        rate = self.done / elapsed if elapsed > 0 else float("inf")
        self.log(f"{self.label}: {self.done:,}/{self.total:,} {self.unit} ({100 * self.done / max(self.total, 1):.0f} %), "
                 f"{rate:,.0f} {self.unit}/s, {eta(self.done, self.total, elapsed)}")


class Phases:
    """Wall-clock of the named phases of one step: ``with phases("tags"): ...`` logs "<label>: tags in 1m02s"
    when the phase ends and keeps the seconds in :attr:`seconds` (a step reports them as figures)."""

    def __init__(self, label: str, log: Log | None) -> None:
        self.label, self.log = label, log
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        yield
        self.seconds[name] = time.perf_counter() - t0
        if self.log is not None:
            self.log(f"{self.label}: {name} in {duration(self.seconds[name])}")
