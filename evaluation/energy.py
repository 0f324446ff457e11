"""Energy and memory meters for the LLM-selection benchmark: real sensors only, never a model of them.

:func:`detect_energy_meter` looks for, in order, NVIDIA NVML (``pynvml``, the GPU's total-energy counter, Volta
and newer) and Intel RAPL through powercap (``/sys/class/powercap/intel-rapl:N/energy_uj``, the package domains,
wrap handled; AMD's RAPL appears there too), summed where both read, else Jetson ``tegrastats`` (the board's input
power sampled and integrated). When none is readable it returns ``None`` with the reasons, and the benchmark records energy as not
measured; nothing is ever estimated from a TDP.

:class:`MemorySampler` samples the process's resident memory (``/proc/self/statm``) and, with NVML, the GPU's used
memory, on a thread, for the peak during a block of work.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import threading
import time
from pathlib import Path
from typing import Protocol

POWERCAP = Path("/sys/class/powercap")


class EnergyMeter(Protocol):
    """A sensor: ``start()``, then ``stop()`` returns joules consumed since, by what ``scope`` names."""

    name: str
    scope: str

    def start(self) -> None: ...

    def stop(self) -> float: ...


class RaplMeter:
    """Intel RAPL package domains through powercap (micro-joule counters that wrap at ``max_energy_range_uj``)."""

    name = "rapl"

    def __init__(self, domains: list[Path]):
        self.domains = domains
        self.scope = "CPU package(s): " + ", ".join((d / "name").read_text().strip() for d in domains)
        self._start: list[int] = []

    @staticmethod
    def find(root: Path = POWERCAP) -> list[Path]:
        """The top-level package domains (``intel-rapl:0``, not ``intel-rapl:0:0``: their energy is inside)."""
        if not root.is_dir():
            return []
        return sorted(p for p in root.glob("intel-rapl:*") if re.fullmatch(r"intel-rapl:\d+", p.name)
                      and (p / "energy_uj").exists())

    def _read(self) -> list[int]:
        return [int((d / "energy_uj").read_text()) for d in self.domains]

    def start(self) -> None:
        self._start = self._read()

    def stop(self) -> float:
        total = 0
        for d, a, b in zip(self.domains, self._start, self._read()):
            if b < a:                                       # the counter wrapped
                b += int((d / "max_energy_range_uj").read_text())
            total += b - a
        return total / 1e6


class NvmlMeter:
    """NVIDIA NVML's total-energy counter (milli-joules since the driver loaded) of the GPUs in use."""

    name = "nvml"

    def __init__(self, pynvml, handles: list):
        self.nvml = pynvml
        self.handles = handles
        names = [pynvml.nvmlDeviceGetName(h) for h in handles]
        self.scope = "GPU(s): " + ", ".join(n.decode() if isinstance(n, bytes) else str(n) for n in names)
        self._start: list[int] = []

    def _read(self) -> list[int]:
        return [int(self.nvml.nvmlDeviceGetTotalEnergyConsumption(h)) for h in self.handles]

    def start(self) -> None:
        self._start = self._read()

    def stop(self) -> float:
        return sum(b - a for a, b in zip(self._start, self._read())) / 1e3


TEGRA_POWER = re.compile(r"\b(?:VDD_IN|POM_5V_IN)\s+(\d+)\s*m?W?(?:/\d+m?W?)?")


def parse_tegrastats_power(line: str) -> float | None:
    """The board's input power in watts from one ``tegrastats`` line (``VDD_IN 5120mW/5120mW`` on Orin,
    ``POM_5V_IN 3012/3012`` on Xavier and Nano), or None."""
    m = TEGRA_POWER.search(line)
    return int(m.group(1)) / 1000.0 if m else None


class TegrastatsMeter:
    """Jetson ``tegrastats``: the board's input power sampled every ``interval_ms`` and integrated. The process
    starts at the first ``start()`` and runs until :meth:`close`, so a window costs nothing to open."""

    name = "tegrastats"
    scope = "Jetson board input (VDD_IN / POM_5V_IN)"

    def __init__(self, exe: str, interval_ms: int = 100):
        self.exe = exe
        self.interval_ms = interval_ms
        self._proc: subprocess.Popen | None = None
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._joules = 0.0          # integrated since the process started
        self._mark = 0.0

    def _pump(self) -> None:
        assert self._proc is not None and self._proc.stdout is not None
        last = time.perf_counter()
        for line in self._proc.stdout:
            now = time.perf_counter()
            watts = parse_tegrastats_power(line)
            if watts is not None:
                with self._lock:
                    self._joules += watts * (now - last)
            last = now

    def start(self) -> None:
        if self._proc is None:
            self._proc = subprocess.Popen([self.exe, "--interval", str(self.interval_ms)], stdout=subprocess.PIPE,
                                          text=True)
            self._thread = threading.Thread(target=self._pump, daemon=True)
            self._thread.start()
        with self._lock:
            self._mark = self._joules

    def stop(self) -> float:
        with self._lock:
            return self._joules - self._mark

    def close(self) -> None:
        if self._proc is not None:
            self._proc.terminate()
            self._proc.wait(timeout=5)
            self._proc = None


def _nvml_meter() -> tuple[NvmlMeter | None, str]:
    try:
        import pynvml
    except ImportError:
        return None, "pynvml not importable"
    try:
        pynvml.nvmlInit()
        n = pynvml.nvmlDeviceGetCount()
        handles = [pynvml.nvmlDeviceGetHandleByIndex(i) for i in range(n)]
        visible = os.environ.get("CUDA_VISIBLE_DEVICES")
        if visible and all(v.strip().isdigit() for v in visible.split(",")):
            handles = [handles[int(v)] for v in visible.split(",") if int(v) < n]
        if not handles:
            return None, "NVML found no GPU"
        meter = NvmlMeter(pynvml, handles)
        meter._read()                                       # raises on GPUs without the energy counter
        return meter, ""
    except Exception as exc:    # noqa: BLE001 - pynvml raises its own NVMLError subclasses for every failure
        return None, f"NVML: {type(exc).__name__}: {exc}"


class CombinedMeter:
    """Several sensors read together (a GPU's NVML counter and the CPU packages' RAPL): their joules summed."""

    def __init__(self, meters: list):
        self.meters = meters
        self.name = "+".join(m.name for m in meters)
        self.scope = "; ".join(m.scope for m in meters)

    def start(self) -> None:
        for m in self.meters:
            m.start()

    def stop(self) -> float:
        return sum(m.stop() for m in self.meters)


def detect_energy_meter(powercap: Path = POWERCAP) -> tuple[EnergyMeter | None, list[str]]:
    """Every real sensor that reads, combined: NVML (GPUs) and RAPL (CPU packages) together where both exist, else
    Jetson tegrastats (the whole board); with why each other one was not used. ``None`` when none reads."""
    reasons, meters = [], []
    meter, why = _nvml_meter()
    if meter is not None:
        meters.append(meter)
    else:
        reasons.append(why)
    domains = RaplMeter.find(powercap)
    if domains:
        try:
            rapl = RaplMeter(domains)
            rapl._read()
            meters.append(rapl)
        except OSError as exc:
            reasons.append(f"RAPL: {exc} (energy_uj is often readable by root only)")
    else:
        reasons.append(f"no RAPL domain under {powercap}")
    if meters:
        return (meters[0] if len(meters) == 1 else CombinedMeter(meters)), reasons
    exe = shutil.which("tegrastats")
    if exe:
        return TegrastatsMeter(exe), reasons
    reasons.append("no tegrastats on PATH (not a Jetson)")
    return None, reasons


def rss_bytes() -> int:
    """The process's resident memory now (bytes)."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


class MemorySampler:
    """Peak resident memory (and GPU memory used, with NVML) over a ``with`` block, sampled every ``interval_s``."""

    def __init__(self, interval_s: float = 0.05):
        self.interval_s = interval_s
        self.peak_rss = 0
        self.start_rss = 0
        self.peak_gpu: int | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._gpu = None
        try:
            import pynvml

            pynvml.nvmlInit()
            self._gpu = (pynvml, [pynvml.nvmlDeviceGetHandleByIndex(i) for i in range(pynvml.nvmlDeviceGetCount())])
        except Exception:       # noqa: BLE001 - no NVML: GPU memory is not sampled (and reported as None)
            self._gpu = None

    def _sample(self) -> None:
        self.peak_rss = max(self.peak_rss, rss_bytes())
        if self._gpu is not None:
            nvml, handles = self._gpu
            used = sum(int(nvml.nvmlDeviceGetMemoryInfo(h).used) for h in handles)
            self.peak_gpu = max(self.peak_gpu or 0, used)

    def _run(self) -> None:
        while not self._stop.wait(self.interval_s):
            self._sample()

    def __enter__(self) -> "MemorySampler":
        self.start_rss = rss_bytes()
        self._sample()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self._sample()
