"""Closed loop: operator commands that topple the robot without the command governor stand,
each within the invariants of the operator fuzz campaign (no fall, no flight, no loaded
foot lifted, the ZMP inside the soles in contact, no NaN, no joint past its limit)."""
from pathlib import Path

import numpy as np
import pytest

from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.operator_fuzz import find_failures, model_limits, sole_corners_in_world, sole_polygon
from diagrams.scenario import load_scenario
from systems.stepping.capture_step import CaptureStepState

pytestmark = pytest.mark.slow   # every test is a closed-loop run of seconds

SCENARIOS = Path(__file__).parent / "scenarios"


def run(name: str, *, limit_joints: bool = True, **governor):
    scenario = load_scenario(str(SCENARIOS / f"{name}.yaml"))
    scenario.rmc.limit_joints = limit_joints
    for key, value in governor.items():
        setattr(scenario.governor, key, value)
    result = simulate(MakeHumanoidDiagram(scenario))
    return scenario, result


def invariants(result) -> list:
    return find_failures(result.log, limits=model_limits(), fell=result.fell, fall_reason=result.fall_reason)


@pytest.fixture(scope="module")
def torso():
    return run("torso_roll_pitch")


def test_a_full_torso_roll_and_pitch_stops_at_its_range_and_the_robot_stands(torso):
    scenario, result = torso
    assert invariants(result) == []
    rpy = result.log["rpy_waist"]
    roll_lo, _ = scenario.governor.torso_roll
    _, pitch_hi = scenario.governor.torso_pitch
    tracking = 0.01   # rad: the stabilizer's inclination control about the reference
    assert rpy[:, 0].min() >= roll_lo - tracking and rpy[:, 1].max() <= pitch_hi + tracking
    assert rpy[:, 0].min() < roll_lo + 0.02, "the torso got to its range: slowed, not refused"
    fz = np.minimum(result.log["fz_l"], result.log["fz_r"])
    assert fz.min() > 200.0, "both feet keep their load (no foot unloads, as it did at 3.4 s)"
    assert any(r.startswith("torso command slowed") for r in result.log["supervisor_reason"])


def test_the_paper_method_alone_falls_under_the_same_command():
    """Without the governor and the RMC's joint limits the waist rolls and pitches past
    20 deg, one foot unloads and the robot falls."""
    _, result = run("torso_roll_pitch", enabled=False, limit_joints=False)
    assert result.fell


@pytest.fixture(scope="module")
def rotated_into_ground():
    return run("free_foot_rotated_into_ground")


def test_a_free_foot_rotated_toward_the_ground_never_touches_it(rotated_into_ground):
    scenario, result = rotated_into_ground
    log = result.log
    assert invariants(result) == []
    assert np.all(log["support_state"] == "LS"), "no capture step, no touchdown"
    assert log["fz_r"].max() < 1.0, "the free foot never carries load"
    assert not log["capture_step_state"][:, CaptureStepState.column("phase")].any()
    corners = sole_corners_in_world(sole_polygon(log, "right"), log["p_r_sole"], log["rpy_r_sole"])[:, :, 2]
    assert corners.min() > 0.5 * scenario.governor.foot_corner_clearance
    assert any(r.startswith("free foot held above the ground") for r in log["supervisor_reason"])


def test_a_lifted_left_foot_rotated_toward_the_ground_keeps_its_clearance():
    scenario, result = run("left_foot_lifted_then_rotated")
    log = result.log
    assert invariants(result) == []
    assert "RS" in set(log["support_state"])
    after_lift = log["t"] > 4.5
    assert log["fz_l"][after_lift].max() < 1.0
    corners = sole_corners_in_world(sole_polygon(log, "left"), log["p_l_sole"][after_lift],
                                     log["rpy_l_sole"][after_lift])[:, :, 2]
    assert corners.min() > 0.5 * scenario.governor.foot_corner_clearance


def test_a_rolled_torso_holds_the_com_shift_at_the_hip_roll_limit_instead_of_dragging_a_foot():
    """The CoM shift onto the left foot stops where the left hip roll meets its limit (the
    reason asks the operator to turn the torso back): no foot is dragged, no capture step."""
    from systems.humanoid_model import JOINT_NAMES
    scenario, result = run("torso_rolled_then_foot_lifted")
    log = result.log
    assert invariants(result) == []
    assert any(r.startswith("CoM shift held") for r in log["supervisor_reason"])
    assert not log["capture_step_state"][:, CaptureStepState.column("phase")].any()
    assert np.max(np.abs(log["p_r_sole"][:, :2] - log["p_r_sole"][0, :2])) < 0.005, "the right foot did not slide"
    hip = JOINT_NAMES.index("l_hip_roll")
    lower, upper = model_limits().q_lower[hip], model_limits().q_upper[hip]
    assert lower < log["q_ref"][:, hip].min() and log["q_ref"][:, hip].max() < upper, "never clamped at its limit"


def test_jvrc1_at_rest_on_one_narrow_sole_does_not_step():
    """JVRC-1 on its right foot, the left one rising, the torso rolled and pitched: its
    capture point stays near the sole's centre, and the early trigger (at most half the
    sole's 42 mm inscribed half-width from the edge) never fires: no capture step, both
    feet never unloaded, the stance foot where it landed."""
    scenario, result = run("jvrc1_at_rest_on_a_narrow_sole")
    log = result.log
    assert scenario.robot == "jvrc1"
    assert find_failures(log, limits=model_limits("jvrc1"), fell=result.fell, fall_reason=result.fall_reason) == []
    assert "RS" in set(log["support_state"]) and log["support_state"][-1] == "RS"
    assert not log["capture_step_state"][:, CaptureStepState.column("phase")].any()
    after_cs = log["t"] > 8.0
    p = log["p_r_sole"][after_cs, :2]
    assert np.max(np.abs(p - p[0])) < 0.002, "the stance foot did not move"
