"""systems/scalar.py: clamp and clip agree with np.clip, norm with np.linalg.norm and
any_nonzero with ndarray.any(), bit for bit, NaN included."""
import math

import numpy as np
import pytest

from systems.scalar import any_nonzero, clamp, clip, norm


@pytest.mark.parametrize("x", [-2.0, -1.0, 0.3, 1.0, 5.0, np.float64(0.7), 3])
def test_clamp_matches_np_clip(x):
    assert clamp(x, -1.0, 1.0) == float(np.clip(x, -1.0, 1.0))
    assert isinstance(clamp(x, -1.0, 1.0), float)


def test_clamp_keeps_nan():
    assert math.isnan(clamp(float("nan"), 0.0, 1.0))


def test_norm_is_np_linalg_norm_bit_for_bit():
    rng = np.random.default_rng(3)
    for size in (2, 3, 4, 6):
        for _ in range(200):
            v = rng.normal(size=size) * 10.0 ** rng.integers(-8, 3)
            assert norm(v) == float(np.linalg.norm(v))
    assert norm(np.zeros(3)) == 0.0
    assert math.isnan(norm(np.array([1.0, float("nan")])))


@pytest.mark.parametrize("v", [np.zeros(3), np.array([0.0, -0.0]), np.array([0.0, 1e-300]),
                               np.array([0.0, float("nan")]), np.array([False, True]), np.zeros(0)])
def test_any_nonzero_is_ndarray_any(v):
    assert any_nonzero(v) == bool(v.any())


def test_clip_is_np_clip_bit_for_bit_in_place_or_not():
    rng = np.random.default_rng(5)
    lower, upper = -rng.uniform(0.1, 2.0, 7), rng.uniform(0.1, 2.0, 7)
    for _ in range(200):
        x = rng.normal(size=7) * 2.0
        x[rng.integers(7)] = float("nan")
        expected = np.clip(x, lower, upper)
        np.testing.assert_array_equal(clip(x, lower, upper), expected)
        out = x.copy()
        assert clip(out, lower, upper, out=out) is out
        np.testing.assert_array_equal(out, expected)
    np.testing.assert_array_equal(clip(np.array([-3.0, 0.5, 3.0]), -1.0, 1.0), [-1.0, 0.5, 1.0])
