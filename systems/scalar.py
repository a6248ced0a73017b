"""Scalar helpers for the per-tick kernels (numpy's ufuncs cost microseconds on a scalar)."""
import math

import numpy as np


def clamp(x, low: float, high: float) -> float:
    """min(max(x, low), high) as a float, NaN kept (np.clip on a scalar costs ~5 us)."""
    x = float(x)
    return x if x != x else (low if x < low else high if x > high else x)


def clip(x, lower, upper, out=None):
    """``x`` clipped to [``lower``, ``upper``] elementwise, NaN kept, into ``out`` if given:
    np.clip's values without its call overhead (three Python wrappers, about 4 µs)."""
    return np.minimum(np.maximum(x, lower, out=out), upper, out=out)


def norm(v) -> float:
    """The Euclidean norm of a short float vector: np.linalg.norm's own formula,
    sqrt(v . v), without its call overhead (about 3 µs)."""
    return math.sqrt(v.dot(v))


def any_nonzero(v) -> bool:
    """Whether any element of the array ``v`` is non-zero (NaN counts): ndarray.any()
    without its Python wrapper (2 µs a call)."""
    return np.count_nonzero(v) > 0
