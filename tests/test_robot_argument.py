"""One robot description passed to the systems: the scenario's ``robot`` field, the
systems built with ``robot=HUMANOID`` against their defaults, the leg solver chosen by the
description, and the systems that already build for JVRC-1 (32 joints)."""
import textwrap

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant

from diagrams.humanoid_diagram import MakeHumanoidDiagram, initial_positions
from diagrams.scenario import RmcConfig, Scenario, ScenarioError, load_scenario
from models.robot_description import HUMANOID, JVRC1, SIDES, robot_description
from systems.balance_overlay import BalanceOverlay
from systems.stepping.capture_step import CaptureStepState, ReanchorRequest
from systems.sensing.foot_sensors import FootSensors
from systems.supervision.foot_state_machine import SupervisorParams
from systems.supervision.foot_state_supervisor import FootStateSupervisor
from systems.humanoid_model import add_humanoid, make_reference_plant
from systems.balance.leg_ik import leg_ik
from systems.balance.leg_solver import ClosedFormLegSolver, NumericLegSolver, make_leg_solver, measure_leg
from systems.motion.rmc import unsupported_structure
from systems.motion.rmc_motion_generator import RmcMotionGenerator
from stabilizer_inputs import fixed_context
from systems.balance.stabilizer import Stabilizer
from systems.stepping.step_config import CaptureStepConfig
from systems.stepping.step_reflex_system import StepReflexSystem
from systems.balance.stabilizer_laws import StabilizerGains

PERIOD = 0.005


def write(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(textwrap.dedent(text))
    return str(path)


@pytest.fixture(scope="module")
def jvrc1_plant():
    return make_reference_plant(JVRC1)


@pytest.fixture(scope="module")
def q0_humanoid(plant):
    return initial_positions(plant, Scenario())


@pytest.fixture(scope="module")
def q0_jvrc1(jvrc1_plant):
    return initial_positions(jvrc1_plant, Scenario(robot="jvrc1"), JVRC1)


def port_layout(system):
    """(name, kind, size) of every input, then every output port."""
    def layout(port):
        return port.get_name(), str(port.get_data_type()), port.size()
    return ([layout(system.get_input_port(i)) for i in range(system.num_input_ports())],
            [layout(system.get_output_port(i)) for i in range(system.num_output_ports())])


def discrete_state(system):
    context = system.CreateDefaultContext()
    return [context.get_discrete_state(i).value().copy() for i in range(context.num_discrete_state_groups())]


def assert_same_system(a, b):
    assert port_layout(a) == port_layout(b)
    for x, y in zip(discrete_state(a), discrete_state(b), strict=True):
        np.testing.assert_array_equal(x, y)


# ---------------------------------------------------------------- the scenario's robot

@pytest.mark.parametrize("value", ["jvrc", "HUMANOID", "", "hrp2", "humanoid "])
def test_an_unknown_robot_is_refused_naming_the_field_and_the_allowed_names(tmp_path, value):
    with pytest.raises(ScenarioError, match=r"^robot: .* is not allowed; must be one of humanoid, jvrc1$"):
        load_scenario(write(tmp_path, f"base: standing\nrobot: {value!r}\n"))
    with pytest.raises(ValueError, match=r"^robot: .* is not allowed; must be one of humanoid, jvrc1$"):
        robot_description(value)


def test_a_robot_that_is_not_a_name_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match=r"^robot: expected a string, got 5"):
        load_scenario(write(tmp_path, "robot: 5\n"))


def test_the_scenario_names_its_robot_and_is_checked_against_it(tmp_path):
    assert load_scenario("standing").robot == "humanoid"
    s = load_scenario(write(tmp_path, "base: standing\nrobot: jvrc1\n"))
    assert s.robot == "jvrc1" and s.stance.joints is None   # unset: the robot's half-sitting
    with pytest.raises(ScenarioError, match=r"^stance\.joints\.r_elbow: .* must be a non-leg joint name of jvrc1"):
        load_scenario(write(tmp_path, "base: standing\nrobot: jvrc1\nstance: {joints: {r_elbow: -0.5}}\n"))
    with pytest.raises(ScenarioError, match=r"^stance\.waist_height: .* must be in \(0\.55, 0\.85\) m \(jvrc1\)"):
        load_scenario(write(tmp_path, "base: standing\nrobot: jvrc1\nstance: {waist_height: 0.52}\n"))
    # JVRC-1's sole is 84 mm wide: a 45 mm ZMP margin fits the project's model's, not its
    margin = "supervisor: {zmp_margin: 0.045}\n"
    with pytest.raises(ScenarioError, match=r"^supervisor\.zmp_margin: 0\.045 is not allowed; must be in \[0, 0\.042\)"):
        load_scenario(write(tmp_path, "base: standing\nrobot: jvrc1\n" + margin))
    assert load_scenario(write(tmp_path, "base: standing\n" + margin)).supervisor.zmp_margin == 0.045


def test_jvrc1_builds_the_diagram_now_that_rmc_solves_limbs_of_any_length():
    assert unsupported_structure(HUMANOID) == ""
    assert unsupported_structure(JVRC1) == ""
    assert JVRC1.body_box is not None
    station = MakeHumanoidDiagram(Scenario(robot="jvrc1", duration=0.1))
    assert station.robot is JVRC1


def test_the_station_carries_the_scenarios_robot():
    station = MakeHumanoidDiagram(Scenario(duration=0.1))
    assert station.robot is HUMANOID
    for name in ("supervisor", "rmc", "stabilizer"):
        assert station.systems[name].robot is HUMANOID


# ---------------------------------------------------------------- robot=HUMANOID is the default

def test_foot_sensors_with_the_humanoid_are_the_default(plant):
    assert_same_system(FootSensors(plant, robot=HUMANOID), FootSensors(plant))


def test_the_supervisor_with_the_humanoid_is_the_default():
    r_ref = [0.0125, 0.0, 0.76]
    explicit = FootStateSupervisor(SupervisorParams(), r_ref, robot=HUMANOID)
    assert_same_system(explicit, FootStateSupervisor(SupervisorParams(), r_ref))
    assert explicit.get_reanchor_input_port().size() == ReanchorRequest.SIZE == 1 + 37 + 3


def test_the_rmc_generator_with_the_humanoid_is_the_default(q0_humanoid):
    explicit = RmcMotionGenerator(RmcConfig(), q0_humanoid, PERIOD, robot=HUMANOID)
    default = RmcMotionGenerator(RmcConfig(), q0_humanoid, PERIOD)
    assert_same_system(explicit, default)
    assert explicit.rmc.joint_names == HUMANOID.joint_names


def test_the_stabilizer_with_the_humanoid_is_the_default(q0_humanoid):
    explicit = Stabilizer(StabilizerGains(), q0_humanoid, PERIOD, robot=HUMANOID)
    assert_same_system(explicit, Stabilizer(StabilizerGains(), q0_humanoid, PERIOD))
    assert isinstance(explicit.legs, ClosedFormLegSolver)


def test_the_balance_overlay_with_the_humanoid_is_the_default():
    class NoMeshcat:
        def SetObject(self, *args):
            pass

    assert port_layout(BalanceOverlay(NoMeshcat(), robot=HUMANOID)) == port_layout(BalanceOverlay(NoMeshcat()))


# ---------------------------------------------------------------- the leg solver

def test_the_closed_form_solver_is_leg_ik_itself():
    legs = make_leg_solver(None, HUMANOID)
    assert isinstance(legs, ClosedFormLegSolver)
    assert legs.ankle_height == HUMANOID.leg.ankle_height
    assert legs.leg_length == HUMANOID.leg.thigh + HUMANOID.leg.shank
    p_WB, R_WB = np.array([0.01, 0.02, 0.70]), RotationMatrix(RollPitchYaw(0.02, -0.05, 0.1)).matrix()
    for side, y in (("left", 0.1), ("right", -0.09)):
        p_WS, R_WS = np.array([0.05, y, 0.0]), RotationMatrix(RollPitchYaw(0.0, 0.03, 0.05)).matrix()
        np.testing.assert_array_equal(legs.solve(side, p_WB, R_WB, p_WS, R_WS), leg_ik(side, p_WB, R_WB, p_WS, R_WS))


def test_the_models_leg_is_the_descriptions(plant):
    leg = HUMANOID.leg
    for side, sign in (("left", 1.0), ("right", -1.0)):
        hip, ankle_height, length = measure_leg(plant, HUMANOID, side)
        np.testing.assert_allclose(hip, [0.0, sign * leg.hip_y, leg.hip_z], atol=1e-12)
        assert ankle_height == pytest.approx(leg.ankle_height, abs=1e-12)
        assert length == pytest.approx(leg.thigh + leg.shank, abs=1e-12)


def test_jvrc1s_legs_are_solved_numerically_from_its_measured_geometry(jvrc1_plant, q0_jvrc1):
    with pytest.raises(ValueError, match="jvrc1: its legs have no closed form"):
        make_leg_solver(None, JVRC1)
    legs = make_leg_solver(jvrc1_plant, JVRC1)
    assert isinstance(legs, NumericLegSolver)
    np.testing.assert_allclose(legs.hip_offset("left"), [0.0, 0.096, 0.0], atol=1e-9)
    assert legs.ankle_height == pytest.approx(0.1077, abs=1e-4)
    assert legs.leg_length == pytest.approx(np.hypot(0.02, 0.746), abs=1e-4)
    context = jvrc1_plant.CreateDefaultContext()
    jvrc1_plant.SetPositions(context, q0_jvrc1)
    X_WB = jvrc1_plant.GetBodyByName(JVRC1.base_body).EvalPoseInWorld(context)
    for side in SIDES:
        X_WS = jvrc1_plant.GetFrameByName(JVRC1.sole_frames[side]).CalcPoseInWorld(context)
        q = legs.solve(side, X_WB.translation(), X_WB.rotation().matrix(), X_WS.translation(), X_WS.rotation().matrix())
        np.testing.assert_allclose(q, q0_jvrc1[7:][JVRC1.limb_slice(f"{side}_leg")], atol=1e-6)


# ---------------------------------------------------------------- JVRC-1's 32 joints

def test_jvrc1s_stance_stands_on_its_soles(jvrc1_plant, q0_jvrc1):
    assert q0_jvrc1.shape == (7 + 32,)
    context = jvrc1_plant.CreateDefaultContext()
    jvrc1_plant.SetPositions(context, q0_jvrc1)
    for side in SIDES:
        X_WS = jvrc1_plant.GetFrameByName(JVRC1.sole_frames[side]).CalcPoseInWorld(context)
        assert abs(X_WS.translation()[2]) < 1e-3 and X_WS.rotation().matrix()[2, 2] > 1.0 - 1e-9
    np.testing.assert_allclose(q0_jvrc1[7:][JVRC1.limb_slice("right_arm")][[1, 3]], [-0.2, -0.5])


def test_foot_sensors_for_jvrc1_read_its_32_joint_state():
    plant = MultibodyPlant(0.005)
    add_humanoid(plant, robot=JVRC1)
    plant.Finalize()
    sensors = FootSensors(plant, robot=JVRC1)
    assert sensors.get_state_input_port().size() == (7 + 32) + (6 + 32)
    assert sensors.GetOutputPort("sole_poses").size() == 8


def test_the_supervisor_for_jvrc1_takes_its_reanchor_request():
    supervisor = FootStateSupervisor(SupervisorParams(), [0.0, 0.0, 0.8], robot=JVRC1)
    assert supervisor.get_reanchor_input_port().size() == 1 + 39 + 3 == ReanchorRequest.size_for(39)


def test_a_reanchor_request_packs_any_robots_positions():
    q = np.arange(39.0)
    request = ReanchorRequest.from_vector(ReanchorRequest(count=3, q=q, com=np.array([0.1, 0.2, 0.8])).to_vector())
    assert request.count == 3 and request.q.shape == (39,)
    np.testing.assert_array_equal(request.q, q)
    np.testing.assert_array_equal(request.com, [0.1, 0.2, 0.8])


def test_the_stabilizer_for_jvrc1_has_its_32_joints_and_solves_its_legs(jvrc1_plant, q0_jvrc1):
    stabilizer = Stabilizer(StabilizerGains(), q0_jvrc1, PERIOD, robot=JVRC1)
    for name in ("q_ref", "v_ref", "joint_positions"):
        assert stabilizer.GetInputPort(name).size() == 32
    assert stabilizer.get_desired_state_output_port().size() == 64
    step_reflex = StepReflexSystem(CaptureStepConfig(), PERIOD, robot=JVRC1)
    assert step_reflex.get_reanchor_output_port().size() == 1 + 39 + 3
    assert step_reflex.get_capture_step_state_output_port().size() == CaptureStepState.SIZE
    with pytest.raises(ValueError, match="q0: expected 39 generalized positions of jvrc1"):
        Stabilizer(StabilizerGains(), q0_jvrc1[:37], PERIOD, robot=JVRC1)
    # at rest, the laws' offsets zero: the legs' IK gives back the reference legs
    context = jvrc1_plant.CreateDefaultContext()
    jvrc1_plant.SetPositions(context, q0_jvrc1)
    X_WS = {s: jvrc1_plant.GetFrameByName(JVRC1.sole_frames[s]).CalcPoseInWorld(context) for s in SIDES}
    X_WB = jvrc1_plant.GetBodyByName(JVRC1.base_body).EvalPoseInWorld(context)
    centres = {s: X_WS[s].multiply(np.r_[JVRC1.sole_center(s), 0.0]) for s in SIDES}
    weight = jvrc1_plant.CalcTotalMass(context) * 9.81
    wrench = {s: np.r_[np.cross(centres[s] - X_WS[s].translation(), [0.0, 0.0, weight / 2]), 0.0, 0.0, weight / 2]
              for s in SIDES}
    zmp = 0.5 * (centres["left"][:2] + centres["right"][:2])
    rpy = RollPitchYaw(X_WB.rotation()).vector()
    values = {"q_ref": q0_jvrc1[7:], "v_ref": np.zeros(32), "base_pose_ref": q0_jvrc1[:7], "waist_rpy_ref": rpy,
              "zmp_ref": zmp, "support_feet": [1.0, 1.0], "wrench_l": wrench["left"], "wrench_r": wrench["right"],
              "zmp": zmp, "waist_rpy": rpy, "waist_angular_velocity": np.zeros(3), "p_waist": X_WB.translation(),
              "com": jvrc1_plant.CalcCenterOfMassPositionInWorld(context), "com_velocity": np.zeros(3)}
    stabilizer_context = fixed_context(stabilizer, values)
    stabilizer_context.SetDiscreteState(stabilizer.EvalUniquePeriodicDiscreteUpdate(stabilizer_context))
    q_cmd = stabilizer.get_desired_state_output_port().Eval(stabilizer_context)[:32]
    np.testing.assert_allclose(q_cmd, q0_jvrc1[7:], atol=1e-6)


def test_the_rmc_generator_builds_for_jvrc1(q0_jvrc1):
    """Its 7-joint arms and 3-joint neck are solved limb by limb (tests/test_rmc_any_length.py)."""
    generator = RmcMotionGenerator(RmcConfig(), q0_jvrc1, PERIOD, robot=JVRC1)
    assert generator.robot is JVRC1
