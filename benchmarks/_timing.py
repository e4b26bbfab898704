"""Timing helper shared by the benchmark scripts (run as ``python benchmarks/bench_*.py``, so
this folder is on ``sys.path``)."""

import time


def best_of(fn, repeat: int) -> float:
    """Wall-clock seconds of the fastest of ``repeat`` calls of ``fn()``: the minimum is the
    run least disturbed by the rest of the machine."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)
