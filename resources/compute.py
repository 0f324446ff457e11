"""Sharing the machine's cores between build steps that run side by side.

The main job runs up to one step per core (``pipelines/definitions.py``). A torch-heavy step (an embedding
index, the GAT) holds a :class:`CpuShare` while it computes: a lease file named by its process id in a folder
shared by every build on the machine. At safe points (between encoder batches, between epochs) the step calls
:meth:`CpuShare.apply`, which sets torch's thread count to ``cores // live leases``: two heavy steps at once get
one thread each instead of oversubscribing with two each, and the one left gets both cores back as soon as the
other ends. A lease of a process that died is ignored.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path
from typing import Callable


Log = Callable[[str], None]


def cpu_count() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def lease_dir() -> Path:
    """The machine-wide lease folder (one per user)."""
    return Path(tempfile.gettempdir()) / f"nutri-atlas-cpu-{os.getuid()}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class CpuShare:
    """A lease on a share of the cores for one step; use as a context manager and call :meth:`apply` often."""

    def __init__(self, name: str, log: Log | None = None, folder: Path | None = None, cores: int | None = None,
                 min_interval_s: float = 2.0) -> None:
        self.name, self.log = name, log
        self.folder = Path(folder) if folder else lease_dir()
        self.cores = cores or cpu_count()
        self.min_interval_s = min_interval_s
        self.threads: int | None = None
        self.changes: list[tuple[float, int]] = []          # (seconds since start, threads) at every change
        self._file = self.folder / f"{os.getpid()}.lease"
        self._t0 = time.perf_counter()
        self._checked = -1e9

    def __enter__(self) -> "CpuShare":
        self.folder.mkdir(parents=True, exist_ok=True)
        self._file.write_text(json.dumps({"name": self.name, "pid": os.getpid(), "since": time.time()}))
        self._t0 = time.perf_counter()
        self.apply(force=True)
        return self

    def __exit__(self, *exc) -> None:
        self._file.unlink(missing_ok=True)

    def holders(self) -> list[str]:
        """Names of the steps holding a live lease (this one included)."""
        names = []
        for f in self.folder.glob("*.lease"):
            try:
                pid = int(f.stem)
                info = json.loads(f.read_text())
            except (ValueError, json.JSONDecodeError, FileNotFoundError):
                continue
            if _alive(pid):
                names.append(str(info.get("name", pid)))
            else:
                f.unlink(missing_ok=True)
        return sorted(names)

    def share(self) -> int:
        """Threads for this step now: the cores divided among the live leases (at least one)."""
        return max(1, self.cores // max(1, len(self.holders())))

    def checkpoint(self, *_ignored) -> int:
        """:meth:`apply`, with any arguments ignored (an ``on_batch`` / ``on_epoch`` callback)."""
        return self.apply()

    def apply(self, force: bool = False) -> int:
        """Set torch's intra-op threads to :meth:`share` (checked at most every ``min_interval_s``)."""
        now = time.perf_counter()
        if not force and now - self._checked < self.min_interval_s:
            return self.threads or 1
        self._checked = now
        n = self.share()
        if n != self.threads:
            import torch

            torch.set_num_threads(n)
            self.changes.append((round(now - self._t0, 1), n))
            if self.log is not None:
                others = [h for h in self.holders() if h != self.name]
                self.log(f"{self.name}: {n} torch thread(s) of {self.cores} cores"
                         + (f" (sharing with {', '.join(others)})" if others else ""))
            self.threads = n
        return n
