"""Timing helpers shared by the benchmark scripts (run them as ``python benchmarks/<name>.py``)."""
import time

import numpy as np


def stats(samples):
    """(median, 99th percentile) of durations in seconds, in microseconds."""
    us = np.asarray(samples) * 1e6
    return np.median(us), np.percentile(us, 99)


def time_calls(f, n):
    """Wall time (s) of each of ``n`` calls of ``f()``."""
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return out
