"""The paper's Experiment 1 (Fig. 7) in closed loop: foot position control with balance autonomy."""
import numpy as np
import pytest

from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.scenario import load_scenario
from models.robot_description import robot_description
from systems.humanoid_model import joint_velocity_limits, make_reference_plant
from systems.stepping.capture_step import CaptureStepState

pytestmark = pytest.mark.slow   # every test reads the module's 14 s closed-loop runs

MOTION_START = 1.0  # s, the first operator segment of the scenario
#: the experiment on each robot: the project model's and JVRC-1's (the same operator timeline)
SCENARIOS = ["experiment1", "jvrc1_experiment1"]
RUNS = [(scenario, method) for scenario in SCENARIOS for method in ("full", "paper")]


@pytest.fixture(scope="module", params=RUNS, ids=[f"{s}-{m}" for s, m in RUNS])
def run(request):
    """The experiment on each robot with every system (``full``) and with the paper's method alone."""
    name, method = request.param
    scenario = load_scenario(name)
    scenario.method = method
    assert scenario.rmc.k == 10.0 and scenario.rmc.selection == ["Px", "Py", "Pz", "Lz"]
    assert scenario.input_device.filter_cutoff == 200.0
    assert scenario.operator == load_scenario("experiment1").operator   # the paper's timeline
    return simulate(MakeHumanoidDiagram(scenario))


def motion(log):
    return (log["t"] >= MOTION_START) & (log["t"] <= 13.5)


def test_no_fall_and_the_right_foot_stays_in_the_air(run, request):
    assert not run.fell, run.fall_reason
    log = run.log
    assert set(log["support_state"]) == {"LS"}
    assert np.all(log["fz_r"] == 0.0)
    assert np.all(log["p_r_sole"][:, 2] > 0.02)
    if request.node.callspec.id.endswith("-paper"):
        assert "capture_step_state" not in log, "the paper's method has no step reflex"
    else:
        assert np.all(log["capture_step_state"][:, CaptureStepState.column("phase")] == 0), \
            "no capture step while the operator drives the foot"


def test_right_foot_travels_at_least_10_cm_each_way(run):
    log = run.log
    i0 = np.searchsorted(log["t"], MOTION_START)
    dx = log["p_r_sole"][:, 0] - log["p_r_sole"][i0, 0]
    assert dx.max() >= 0.10 and dx.min() <= -0.10
    # along x only: y and z of the foot hold within a few millimetres
    assert np.ptp(log["p_r_sole"][motion(log), 1]) < 0.005


def test_torso_moves_opposite_to_the_foot(run):
    log = run.log
    m = motion(log)
    i0 = np.searchsorted(log["t"], MOTION_START)
    foot = log["p_r_sole"][m, 0] - log["p_r_sole"][i0, 0]
    waist = log["p_waist"][m, 0] - log["p_waist"][i0, 0]
    assert np.corrcoef(foot, waist)[0, 1] < -0.95
    assert np.ptp(waist) > 0.015  # the body really moves, by centimetres
    # the CoM itself stays where eq. (5) holds it, over the left sole centre
    assert np.ptp(log["com"][m, 0]) < 0.01


def test_zmp_held_within_15_mm_of_its_initial_position(run):
    log = run.log
    i0 = np.searchsorted(log["t"], MOTION_START)
    deviation = np.linalg.norm(log["zmp"][motion(log)] - log["zmp"][i0], axis=1)
    assert deviation.max() < 0.015


def test_left_support_foot_did_not_move(run):
    log = run.log
    assert np.max(np.abs(log["p_l_sole"] - log["p_l_sole"][0])) < 1e-3


def test_the_joint_speed_limit_never_binds_while_the_operator_drives_the_foot(run):
    """The stabilizer's law 6 (joint commands at most the model's declared velocity limits,
    6 rad/s on the project model) is a safety clamp: Experiment 1's teleoperation stays far below it."""
    limits = joint_velocity_limits(make_reference_plant(robot_description(str(run.log["robot"]))))
    rates = np.abs(np.diff(run.log["q_cmd"], axis=0)) / 0.005
    assert np.all(rates < 0.25 * limits)
    assert np.all(np.abs(run.log["v_joints"]) < 0.25 * limits)
