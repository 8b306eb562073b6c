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


def best_per_call(fns: dict, items, repeat: int = 30) -> dict:
    """Best wall-clock seconds per call of each ``fn(*item)`` over ``items``, the functions taking turns in every
    repeat (short runs, interleaved: on a shared host the load disturbs them alike, and the best run is the
    least disturbed)."""
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(repeat):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            for item in items:
                fn(*item)
            best[name] = min(best[name], (time.perf_counter() - t0) / len(items))
    return best
