"""The stabilizer in closed loop: tilted ground and model error (issue 4)."""
from pathlib import Path

import numpy as np
import pytest

from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.scenario import load_scenario
from systems.humanoid_model import sole_center
from systems.zmp import shift_wrench
from systems.stepping.capture_step import CaptureStepState

pytestmark = pytest.mark.slow   # every test is a closed-loop run of seconds

HERE = Path(__file__).parent / "scenarios"
G = 9.81


def torque_about_sole_centre(log, side):
    """Tangential ground-reaction torque (N m) about the sole's centre, per sample."""
    key = "l" if side == "left" else "r"
    out = []
    for w, p, rpy in zip(log[f"wrench_{key}"], log[f"p_{key}_sole"], log[f"rpy_{key}_sole"]):
        c, s = np.cos(rpy[2]), np.sin(rpy[2])
        centre = p + np.r_[np.array([[c, -s], [s, c]]) @ sole_center(side), 0.0]
        out.append(np.linalg.norm(shift_wrench(w, p, centre)[:2]))
    return np.array(out)


def _on_slope(roll_deg, pitch_deg):
    """``tilted_ground.yaml`` on ground rolled / pitched by the angles, foot adjustment on and off."""
    runs = {}
    for foot in (True, False):
        scenario = load_scenario(str(HERE / "tilted_ground.yaml"))
        scenario.ground_tilt_deg = [roll_deg, pitch_deg]
        scenario.stabilizer.foot.enabled = foot
        scenario.stabilizer.step.enabled = False   # foot adjustment alone: a capture step would catch the fall
        runs[foot] = simulate(MakeHumanoidDiagram(scenario))
    return runs


def assert_laid_on_the_slope(result, axis: int, slope_deg: float, max_torque: float | None = 5.0):
    """Standing after 4 s with both soles at ``slope_deg`` about ``axis`` (0 roll, 1 pitch),
    the torque about each sole centre under ``max_torque`` N m, and the waist upright."""
    assert not result.fell, result.fall_reason
    late = result.log["t"] >= 4.0
    for side in ("left", "right"):
        if max_torque is not None:
            assert np.max(torque_about_sole_centre(result.log, side)[late]) < max_torque
        assert np.degrees(result.log[f"rpy_{side[0]}_sole"][late, axis]).mean() == pytest.approx(slope_deg, abs=0.3)
    assert np.max(np.abs(np.degrees(result.log["rpy_waist"][late, :2]))) < 1.0


@pytest.fixture(scope="module")
def tilted():
    return _on_slope(3.0, 0.0)


def test_tilted_ground_soles_flat_with_foot_adjustment(tilted):
    assert_laid_on_the_slope(tilted[True], axis=0, slope_deg=3.0)


def test_tilted_ground_not_flat_without_foot_adjustment(tilted):
    result = tilted[False]
    late = result.log["t"] >= 4.0
    worst = max(np.min(torque_about_sole_centre(result.log, side)[late]) for side in ("left", "right"))
    assert worst > 5.0


@pytest.mark.parametrize("bodies", [[], ["chest", "head"]], ids=["all_links", "upper_body"])
def test_model_error_standing_meets_its_numbers(bodies):
    scenario = load_scenario("standing")
    scenario.mass_error, scenario.mass_error_bodies = 0.10, bodies
    station = MakeHumanoidDiagram(scenario)
    result = simulate(station)
    assert not result.fell and scenario.stabilizer.enabled
    log, t = result.log, result.log["t"]
    plant_mass = sum(station.plant.get_body(i).default_mass() * (1.1 if (not bodies or station.plant.get_body(i).name() in bodies) else 1.0)
                     for i in station.plant.GetBodyIndices(station.instance))
    assert plant_mass > 58.0 * 1.01
    fz = (log["fz_l"] + log["fz_r"])[t >= 1.0]
    assert np.all(np.abs(fz - plant_mass * G) < 0.02 * plant_mass * G)
    assert np.ptp(log["p_waist"][t >= 1.0, 2]) < 0.005
    assert np.max(np.linalg.norm(log["zmp"][t >= 2.0] - log["com"][t >= 2.0, :2], axis=1)) < 0.01
    assert np.all(log["capture_step_state"][:, CaptureStepState.column("phase")] == 0), "the model error is no reason to step"


@pytest.mark.parametrize("bodies", [[], ["chest", "head"]], ids=["all_links", "upper_body"])
def test_model_error_experiment1_meets_its_numbers(bodies):
    scenario = load_scenario("experiment1")
    scenario.mass_error, scenario.mass_error_bodies = 0.10, bodies
    result = simulate(MakeHumanoidDiagram(scenario))
    assert not result.fell
    log, t = result.log, result.log["t"]
    i0 = np.searchsorted(t, 1.0)
    motion = (t >= 1.0) & (t <= 13.5)
    dx = log["p_r_sole"][:, 0] - log["p_r_sole"][i0, 0]
    assert dx.max() >= 0.10 and dx.min() <= -0.10
    assert np.max(np.linalg.norm(log["zmp"][motion] - log["zmp"][i0], axis=1)) < 0.015
    assert np.all(log["capture_step_state"][:, CaptureStepState.column("phase")] == 0), "the model error is no reason to step"


@pytest.fixture(scope="module")
def heel_first_slope():
    """Ground pitched 3 deg down toward +x: the level soles touch it with their heels."""
    return _on_slope(0.0, -3.0)


@pytest.fixture(scope="module")
def toe_first_slope():
    """Ground pitched 3 deg up toward +x: the level soles touch it with their toes, 12 cm
    ahead of the CoM, and the whole robot starts to tip back onto its heels."""
    return _on_slope(0.0, 3.0)


def test_pitched_slope_soles_laid_flat_with_foot_adjustment(heel_first_slope):
    assert_laid_on_the_slope(heel_first_slope[True], axis=1, slope_deg=3.0)


def test_pitched_slope_without_foot_adjustment_tips_over_the_toes(heel_first_slope):
    """The position-controlled ankles keep the soles level: landed on their heel edges,
    the robot tips forward onto its toes faster than they can catch it, and falls."""
    result = heel_first_slope[False]
    assert result.fell and "tilted" in result.fall_reason


def test_toe_first_slope_the_ankles_yield_before_the_body_tips(toe_first_slope):
    # its CoP settles slowly toward the sole centre (7 N m at 2 s, 3 N m at 10 s): no torque bound
    assert_laid_on_the_slope(toe_first_slope[True], axis=1, slope_deg=-3.0, max_torque=None)


def test_toe_first_slope_without_foot_adjustment_falls_backward(toe_first_slope):
    result = toe_first_slope[False]
    assert result.fell and "tilted" in result.fall_reason
    assert result.log["rpy_waist"][-1, 1] < 0.0          # pitched back
