"""The standing humanoid: issue 2's numbers, from a 10 s closed-loop simulation."""
from pathlib import Path

import numpy as np
import pytest

from diagrams.cli import main
from diagrams.humanoid_diagram import MakeHumanoidDiagram, load_log, simulate
from diagrams.scenario import load_scenario
from systems.zmp import convex_hull, distance_inside_polygon, sole_polygon_in_world

G = 9.81
MASS = 58.0


@pytest.fixture(scope="module")
def standing_log(tmp_path_factory):
    """Exactly issue 2's command: foot-teleop simulate standing --duration 10 --log s.npz."""
    path = tmp_path_factory.mktemp("standing") / "s.npz"
    assert main(["simulate", "standing", "--duration", "10", "--log", str(path), "--quiet"]) == 0
    return load_log(str(path))


def support_hull(log, i):
    pts = np.r_[sole_polygon_in_world("left", log["p_l_sole"][i], log["rpy_l_sole"][i, 2]),
                sole_polygon_in_world("right", log["p_r_sole"][i], log["rpy_r_sole"][i, 2])]
    return convex_hull(pts)


@pytest.mark.slow
def test_log_is_sampled_every_5_ms_with_the_documented_keys(standing_log):
    log = standing_log
    n = len(log["t"])
    assert log["t"][0] == pytest.approx(0.005) and np.allclose(np.diff(log["t"]), 0.005)
    shapes = {"zmp": (n, 2), "com": (n, 3), "com_ref": (n, 3), "support_state": (n,), "fz_l": (n,),
              "fz_r": (n,), "wrench_l": (n, 6), "wrench_r": (n, 6), "p_l_sole": (n, 3), "p_r_sole": (n, 3),
              "p_waist": (n, 3), "rpy_l_sole": (n, 3), "rpy_r_sole": (n, 3), "rpy_waist": (n, 3)}
    for key, shape in shapes.items():
        assert log[key].shape == shape, key
    assert set(log["support_state"]) == {"CS"}
    np.testing.assert_array_equal(log["fz_l"], log["wrench_l"][:, 5])


@pytest.mark.slow
def test_the_log_names_its_robot_so_that_it_can_be_judged_without_the_model(standing_log):
    """``robot``, ``mass`` and the sole polygons are enough to judge the log: the soles
    carry mass * g, and the ZMP lies inside the logged polygons placed at the logged soles."""
    log = standing_log
    assert str(log["robot"]) == "humanoid"
    fz = (log["fz_l"] + log["fz_r"])[log["t"] >= 1.0]
    assert np.all(np.abs(fz - float(log["mass"]) * G) < 0.02 * float(log["mass"]) * G)
    for key in ("sole_polygon_l", "sole_polygon_r"):
        corners = log[key]
        assert corners.ndim == 2 and corners.shape[1] == 2
        x, y = corners[:, 0], corners[:, 1]
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0.0, f"{key} is not counter-clockwise"
    for i in range(0, len(log["t"]), 50):
        pts = []
        for side, key in (("l", "sole_polygon_l"), ("r", "sole_polygon_r")):
            yaw = log[f"rpy_{side}_sole"][i, 2]
            R = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
            pts.append(log[key] @ R.T + log[f"p_{side}_sole"][i, :2])
        assert distance_inside_polygon(log["zmp"][i], convex_hull(np.vstack(pts))) > 0.0, log["t"][i]


@pytest.mark.slow
def test_waist_height_drift_under_5_mm_after_first_second(standing_log):
    z = standing_log["p_waist"][standing_log["t"] >= 1.0, 2]
    assert np.ptp(z) < 0.005


@pytest.mark.slow
def test_total_normal_force_within_2_percent_of_weight(standing_log):
    log = standing_log
    fz = (log["fz_l"] + log["fz_r"])[log["t"] >= 1.0]
    assert np.all(np.abs(fz - MASS * G) < 0.02 * MASS * G)
    # and each foot carries about half in CS
    assert np.all(np.abs(log["fz_l"][log["t"] >= 1.0] - 0.5 * MASS * G) < 0.05 * MASS * G)


@pytest.mark.slow
def test_zmp_inside_support_polygon_throughout(standing_log):
    log = standing_log
    assert np.all(np.isfinite(log["zmp"]))
    for i in range(0, len(log["t"]), 10):
        assert distance_inside_polygon(log["zmp"][i], support_hull(log, i)) > 0.0, log["t"][i]


@pytest.mark.slow
def test_zmp_within_1_cm_of_com_projection_after_2_s(standing_log):
    log = standing_log
    late = log["t"] >= 2.0
    assert np.max(np.linalg.norm(log["zmp"][late] - log["com"][late, :2], axis=1)) < 0.01


@pytest.mark.slow
def test_soles_do_not_move(standing_log):
    log = standing_log
    for key in ("p_l_sole", "p_r_sole"):
        assert np.max(np.abs(log[key] - log[key][0])) < 1e-3


@pytest.mark.slow
def test_forward_push_moves_zmp_and_robot_stays_up():
    scenario = load_scenario(str(Path(__file__).parent / "scenarios" / "push_forward.yaml"))
    pushed = simulate(MakeHumanoidDiagram(scenario))
    assert not pushed.fell
    quiet = load_scenario("standing")
    quiet.duration = scenario.duration
    calm = simulate(MakeHumanoidDiagram(quiet))
    window = (pushed.log["t"] > 2.0) & (pushed.log["t"] < 3.0)
    deviation = np.abs(pushed.log["zmp"][window, 0] - calm.log["zmp"][window, 0]).max()
    assert deviation > 0.01  # the push moves the measured ZMP by more than a centimetre
    # a forward push on the waist moves the ZMP forward first
    i = np.argmax(np.abs(pushed.log["zmp"][window, 0] - calm.log["zmp"][window, 0]))
    assert pushed.log["zmp"][window, 0][i] > calm.log["zmp"][window, 0][i]
    assert abs(pushed.log["p_waist"][-1, 2] - calm.log["p_waist"][-1, 2]) < 0.01


def test_live_operation_through_meshcat_runs_the_same_chain():
    """--meshcat: the operator is the Meshcat keyboard/gamepad source behind the same ports."""
    from conftest import make_local_meshcat
    from systems.operator.meshcat_joystick import MeshcatJoystickSource

    meshcat = make_local_meshcat()
    station = MakeHumanoidDiagram(load_scenario("standing"), meshcat=meshcat, live=True)
    device = station.systems["input_device"]
    assert isinstance(device.source, MeshcatJoystickSource)
    result = simulate(station, duration=0.3)
    assert not result.fell
    assert np.all(result.log["operator_twists"] == 0.0)   # nobody at the keys
    assert set(result.log["support_state"]) == {"CS"}


def test_live_operation_needs_meshcat():
    with pytest.raises(ValueError, match="Meshcat"):
        MakeHumanoidDiagram(load_scenario("standing"), live=True)


@pytest.mark.slow
def test_supervisor_status_for_the_live_display():
    from pydrake.systems.analysis import Simulator
    from diagrams.humanoid_diagram import supervisor_status

    station = MakeHumanoidDiagram(load_scenario("experiment2"))
    simulator = Simulator(station.diagram)
    simulator.AdvanceTo(12.5)   # lifting, r_ref still on its way back to the left sole
    assert supervisor_status(station, simulator.get_context()) == \
        "LBS  lift waits: r_ref not yet at left sole centre"



def test_the_soles_start_deflected_under_the_plants_own_weight():
    """The initial sole penetration is the plant's weight over its sole contacts' series
    stiffness: from the first contact sample on the soles carry about m g."""
    from diagrams.humanoid_diagram import GROUND_STIFFNESS, initial_sole_penetration
    station = MakeHumanoidDiagram(load_scenario("standing"))
    plant = station.plant
    mass = plant.CalcTotalMass(plant.CreateDefaultContext())
    # a sphere at each of the 8 sole corners, ground and sole springs in series
    assert initial_sole_penetration(plant) == pytest.approx(mass * G / (8 * GROUND_STIFFNESS / 2), rel=1e-9)
    # without it the first sample carries 60 % of m g and the next ones up to 116 %
    log = simulate(station, duration=0.05).log
    total = log["fz_l"] + log["fz_r"]
    assert np.all(np.abs(total / (mass * G) - 1.0) < 0.1), total
