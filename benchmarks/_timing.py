"""Timing helper shared by the benchmarks: best wall time of a few repeats (least disturbed by other load)."""
from __future__ import annotations

import time


def best_of(fn, repeat: int = 3) -> float:
    """Best wall-clock seconds of ``repeat`` calls of ``fn()``."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best
