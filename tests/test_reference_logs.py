"""The shipped scenarios' logged signals against a stored reference (tests/reference/):
no speed-up or refactor changes the physics unnoticed.

The runs are a still stance and Experiment 1 in single support, no impacts: in a stable
closed loop a last-bit difference (another CPU's vector code, say) stays far below the
tolerances. A contact-rich run (a push and its capture step) is not compared this way:
there a last-bit difference at touchdown can grow to millimetres; the push tests judge
those by their physics.
"""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "make_reference_logs", Path(__file__).resolve().parent / "reference" / "make_reference_logs.py")
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)

#: how closely each signal must agree: lengths 1 um, forces 1 mN, angles 1 urad
TOLERANCE = {"com": 1e-6, "zmp": 1e-6, "p_waist": 1e-6, "rpy_waist": 1e-6, "p_l_sole": 1e-6, "p_r_sole": 1e-6,
             "fz_l": 1e-3, "fz_r": 1e-3, "q_cmd": 1e-6, "q_ref": 1e-6}


@pytest.mark.parametrize("name, duration", reference.RUNS)
def test_the_logged_signals_agree_with_the_stored_reference(name, duration):
    stored = np.load(reference.path(name))
    now = reference.run(name, duration)
    np.testing.assert_array_equal(now["t"], stored["t"])
    assert set(TOLERANCE) == set(reference.KEYS)
    for key, tol in TOLERANCE.items():
        error = float(np.max(np.abs(now[key] - stored[key])))
        assert error <= tol, f"{name}: {key} differs from the reference by {error:.3g} (tolerance {tol:g})"
    # the reference is a run with something in it: the free foot moves in Experiment 1
    if name == "experiment1":
        assert np.ptp(stored["p_r_sole"][:, 0]) > 0.02 and np.all(stored["fz_r"] == 0.0)
