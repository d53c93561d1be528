"""CPU-share measurement shared by the node benchmarks (bench/xbus.py, bench/natnet.py)."""

from __future__ import annotations

import resource
import time


def process_cpu_s() -> float:
    """User + system CPU seconds of this process (all its threads)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def cpu_over(seconds: float) -> tuple[float, float]:
    """(CPU seconds, wall seconds) this process spends while the caller sleeps ``seconds``."""
    cpu0, t0 = process_cpu_s(), time.monotonic()
    time.sleep(seconds)
    return process_cpu_s() - cpu0, time.monotonic() - t0
