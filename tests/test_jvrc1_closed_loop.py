"""JVRC-1 standing in closed loop: the project model's standing numbers (tests/test_humanoid_diagram.py)
for another robot, from ``foot-teleop simulate jvrc1_standing --duration 5``, and the same
criteria on the project model's ``standing``.

Parametrised by (scenario, robot name) so that other robots' standing scenarios can join.
Criteria over t in [1, 5] s: the waist drifts < 5 mm, the total normal force is within
2 % of m g (m from the plant), the ZMP is inside the support polygon and within 1 cm of
the CoM's ground projection.
"""
import numpy as np
import pytest

from diagrams.cli import main
from diagrams.humanoid_diagram import disturbances_of, load_log
from diagrams.scenario import Disturbance, Scenario, load_scenario, resolved_stance
from models.robot_description import HUMANOID, JVRC1, robot_description
from systems.humanoid_model import make_reference_plant
from systems.zmp import convex_hull, distance_inside_polygon, sole_polygon_in_world

G = 9.81
DURATION = 5.0
T0 = 1.0
STANDING = [("standing", "humanoid"), ("jvrc1_standing", "jvrc1")]


@pytest.fixture(scope="module", params=STANDING, ids=[s for s, _ in STANDING])
def standing(request, tmp_path_factory):
    scenario, robot_name = request.param
    path = tmp_path_factory.mktemp(scenario) / "s.npz"
    assert main(["simulate", scenario, "--duration", str(DURATION), "--log", str(path), "--quiet"]) == 0
    robot = robot_description(robot_name)
    plant = make_reference_plant(robot)
    mass = plant.CalcTotalMass(plant.CreateDefaultContext())
    return load_log(str(path)), robot, mass


def support_hull(log, i, robot):
    pts = np.r_[sole_polygon_in_world("left", log["p_l_sole"][i], log["rpy_l_sole"][i, 2], robot),
                sole_polygon_in_world("right", log["p_r_sole"][i], log["rpy_r_sole"][i, 2], robot)]
    return convex_hull(pts)


def late(log):
    return log["t"] >= T0


@pytest.mark.slow
def test_the_log_is_the_robots_and_runs_to_the_end(standing):
    log, robot, mass = standing
    assert str(log["robot"]) == robot.name
    assert float(log["mass"]) == pytest.approx(mass, rel=1e-6)
    assert log["t"][-1] == pytest.approx(DURATION, abs=0.006)
    assert log["q_joints"].shape[1] == robot.num_joints


@pytest.mark.slow
def test_waist_drifts_under_5_mm(standing):
    log, _, _ = standing
    p = log["p_waist"][late(log)]
    assert np.max(np.linalg.norm(p - p[0], axis=1)) < 0.005


@pytest.mark.slow
def test_total_normal_force_within_2_percent_of_weight(standing):
    log, _, mass = standing
    fz = (log["fz_l"] + log["fz_r"])[late(log)]
    assert np.all(np.abs(fz - mass * G) < 0.02 * mass * G)


@pytest.mark.slow
def test_zmp_inside_the_support_polygon(standing):
    log, robot, _ = standing
    assert np.all(np.isfinite(log["zmp"]))
    for i in np.flatnonzero(late(log)):
        assert distance_inside_polygon(log["zmp"][i], support_hull(log, i, robot)) > 0.0, log["t"][i]


@pytest.mark.slow
def test_zmp_within_1_cm_of_the_com_projection(standing):
    log, _, _ = standing
    k = late(log)
    assert np.max(np.linalg.norm(log["zmp"][k] - log["com"][k, :2], axis=1)) < 0.01


# ---------------------------------------------------------------- the scenario (fast)

def test_the_shipped_scenario_is_jvrc1_in_its_half_sitting_stance():
    s = load_scenario("jvrc1_standing")
    assert s.robot == "jvrc1" and s.disturbances == [] and s.operator == []
    assert s.stance.left_foot == [0.0, 0.096, 0.0] and s.stance.right_foot == [0.0, -0.096, 0.0]
    assert s.stance.waist_height == 0.819
    assert s.stance.joints is None          # the robot's half-sitting


def test_unset_stance_fields_are_the_robots():
    for robot, y, z in ((HUMANOID, 0.095, 0.7275), (JVRC1, 0.096, 0.819)):
        st = resolved_stance(Scenario(robot=robot.name).stance, robot)
        assert st.left_foot == [0.0, y, 0.0] and st.right_foot == [0.0, -y, 0.0]
        assert st.waist_height == z
    st = Scenario().stance
    st.waist_height = 0.7
    assert resolved_stance(st, JVRC1).waist_height == 0.7     # a set field is kept
    assert load_scenario("standing").stance.waist_height is None   # standing: the robot's


def test_a_disturbance_without_a_body_pushes_the_robots_base():
    for robot in (HUMANOID, JVRC1):
        s = Scenario(robot=robot.name, disturbances=[Disturbance(start=1.0, end=1.1, force=[10.0, 0.0, 0.0]),
                                                     Disturbance(start=2.0, end=2.1, body="head", force=[0.0] * 3)])
        assert [d.body for d in disturbances_of(s, robot)] == [robot.base_body, "head"]
        assert s.disturbances[0].body == ""       # the scenario itself is not changed
