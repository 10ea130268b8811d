"""What the benchmark scripts share: the best-of-N timer and the machine line."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable


def best_time(fn: Callable[[], object], repeat: int) -> float:
    """The fastest of ``repeat`` calls, in seconds (the least disturbed by a shared machine)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def machine() -> str:
    """Architecture, CPU count and platform, for RESULTS.md."""
    return f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.platform()}"
