"""Tests of systems/balance/stabilizer.py: the Stabilizer LeafSystem alone, every input fixed.

The reference is the standing scenario's configuration q0; the wrenches put half the
weight at each sole centre and the ZMP at their midpoint, so the inputs are consistent
and only the perturbation a test adds (IMU tilt, ZMP offset) drives the laws. The
commanded configuration is checked by forward kinematics on a separate plant.

The system declares only a periodic discrete update (no forced one), so one tick is
``EvalUniquePeriodicDiscreteUpdate``; ``CalcForcedDiscreteVariableUpdate`` would leave
the state as it is.
"""
import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import PortDataType

from stabilizer_inputs import (PERIOD, consistent_inputs, desired, fixed_context, held_waist, plant_sole_in_waist,
                               sole_wrench, tick)
from systems.humanoid_model import (JOINT_NAMES, LEG_SLICES, NUM_JOINTS, SOLE_FRAMES, joint_position_limits,
                                     joint_velocity_limits)
from systems.balance.stabilizer import DCM_AFTER_PUSH, DCM_OFF, Stabilizer
from systems.balance.stabilizer_laws import (SIDES, DcmFeedbackGains, InclinationGains, JointLimitGains, StabilizerGains,
                                     StabilizerState)
from systems.stepping.step_reflex import StepCommand

INPUTS = {"q_ref": 30, "v_ref": 30, "base_pose_ref": 7, "waist_rpy_ref": 3, "zmp_ref": 2, "support_feet": 2,
          "joint_positions": 30}
ABSTRACT_INPUTS = ("measurement", "step_plan", "step_command")
LEGS = slice(0, 12)


@pytest.fixture(scope="module")
def stabilizer(q0):
    return Stabilizer(StabilizerGains(), q0, PERIOD)


# ---------------------------------------------------------------------------------------------

def test_ports(stabilizer):
    assert stabilizer.num_input_ports() == len(INPUTS) + len(ABSTRACT_INPUTS)
    for name, size in INPUTS.items():
        assert stabilizer.GetInputPort(name).size() == size
    for name in ABSTRACT_INPUTS:
        assert stabilizer.GetInputPort(name).get_data_type() == PortDataType.kAbstractValued
    assert stabilizer.num_output_ports() == 6
    assert stabilizer.get_dcm_feedback_output_port().size() == 1
    assert stabilizer.get_modified_poses_output_port().get_name() == "modified_poses"
    assert stabilizer.get_reference_poses_output_port().get_name() == "reference_poses"
    assert stabilizer.get_desired_state_output_port().get_name() == "desired_state"
    assert stabilizer.get_desired_state_output_port().size() == 2 * NUM_JOINTS
    assert stabilizer.get_stabilizer_state_output_port().get_name() == "stabilizer_state"
    assert stabilizer.get_stabilizer_state_output_port().size() == StabilizerState.SIZE
    assert stabilizer.GetOutputPort("desired_state").size() == 60
    assert stabilizer.get_zmp_reference_output_port().size() == 2


def test_rejects_invalid_gains(q0):
    with pytest.raises(ValueError, match=r"stabilizer\.inclination\.T: 0\.0"):
        Stabilizer(StabilizerGains(inclination=InclinationGains(T=0.0)), q0)


def test_one_periodic_update_every_period(stabilizer):
    event = stabilizer.GetUniquePeriodicDiscreteUpdateAttribute()
    assert event.period_sec() == PERIOD and event.offset_sec() == 0.0


def test_initial_output_is_q0_at_rest(stabilizer, q0):
    context = stabilizer.CreateDefaultContext()
    np.testing.assert_array_equal(desired(stabilizer, context), np.r_[q0[7:], np.zeros(NUM_JOINTS)])
    x = stabilizer.get_stabilizer_state_output_port().Eval(context)
    np.testing.assert_array_equal(x, StabilizerState().to_vector())


def test_consistent_inputs_command_the_reference(stabilizer, q0, reference):
    context = fixed_context(stabilizer, consistent_inputs(q0, reference))
    for _ in range(5):
        tick(stabilizer, context)
        np.testing.assert_allclose(desired(stabilizer, context)[:NUM_JOINTS], q0[7:], rtol=0, atol=1e-9)
    x = stabilizer.get_stabilizer_state_output_port().Eval(context)
    np.testing.assert_allclose(np.delete(x, [4, 5]), 0.0, atol=1e-9)


def test_desired_state_is_q_cmd_then_v_ref(stabilizer, q0, reference):
    v_ref = np.linspace(-0.3, 0.3, NUM_JOINTS)
    values = consistent_inputs(q0, reference, v_ref=v_ref)
    values["waist_rpy"] = values["waist_rpy"] + [0.0, 0.05, 0.0]
    context = fixed_context(stabilizer, values)
    tick(stabilizer, context, 3)
    out = desired(stabilizer, context)
    assert out.shape == (2 * NUM_JOINTS,)
    np.testing.assert_array_equal(out[NUM_JOINTS:], v_ref)
    # arms, chest, neck and hands pass through; the legs carry the correction
    np.testing.assert_array_equal(out[12:NUM_JOINTS], q0[7 + 12:])
    assert np.max(np.abs(out[LEGS] - q0[7:19])) > 1e-4


def test_imu_pitched_forward_pitches_the_waist_back(stabilizer, plant, q0, reference):
    values = consistent_inputs(q0, reference)
    values["waist_rpy"] = values["waist_rpy"] + [0.0, 0.05, 0.0]   # the waist leans forward
    context = fixed_context(stabilizer, values)
    n = 10
    tick(stabilizer, context, n)
    q_cmd = desired(stabilizer, context)[:NUM_JOINTS]
    phi = StabilizerState.from_vector(stabilizer.get_stabilizer_state_output_port().Eval(context)).phi
    assert phi[1] < 0 and phi[0] == 0.0
    ref_pitch = RollPitchYaw(reference["X_WB"].rotation()).pitch_angle()
    for side in SIDES:
        X = held_waist(plant, q0, q_cmd, reference, side)
        rpy = RollPitchYaw(X.rotation())
        assert rpy.pitch_angle() < ref_pitch - 1e-3
        # by exactly the inclination correction, about the waist origin (which stays put)
        assert rpy.pitch_angle() == pytest.approx(ref_pitch + phi[1], abs=1e-9)
        assert rpy.roll_angle() == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_allclose(X.translation(), reference["X_WB"].translation(), atol=1e-9)
    # the correction is the law's: n ticks of -k_incl * e with the leak
    g = stabilizer.gains
    expected = 0.0
    for _ in range(n):
        expected = expected + PERIOD * (-g.inclination.k * 0.05 - expected / g.inclination.T)
    assert phi[1] == pytest.approx(expected, rel=1e-12)


def test_zmp_behind_the_reference_moves_the_waist_forward(stabilizer, plant, q0, reference):
    # the soles' CoPs (and the ZMP) 3 cm behind their centres: consistent, so the ankles keep still
    context = fixed_context(stabilizer, consistent_inputs(q0, reference, shift=np.array([-0.03, 0.0])))
    tick(stabilizer, context, 20)
    state = StabilizerState.from_vector(stabilizer.get_stabilizer_state_output_port().Eval(context))
    assert state.dp[0] > 0 and abs(state.dp[1]) < 1e-12
    for s in SIDES:
        np.testing.assert_allclose(state.ankle[s], 0.0, atol=1e-9)
    q_cmd = desired(stabilizer, context)[:NUM_JOINTS]
    for side in SIDES:
        X = held_waist(plant, q0, q_cmd, reference, side)
        dx = X.translation() - reference["X_WB"].translation()
        assert dx[0] == pytest.approx(state.dp[0], abs=1e-9) and dx[0] > 0
        np.testing.assert_allclose(dx[1:], 0.0, atol=1e-9)


def test_reference_zmp_on_the_left_sole_lowers_the_left_sole(plant, q0, reference):
    # a capture point 10 cm from the reference ZMP would start law 4's push feedback too,
    # which turns the ankles: this is the force difference alone
    stabilizer = Stabilizer(StabilizerGains(dcm=DcmFeedbackGains(push=False)), q0, PERIOD)
    values = consistent_inputs(q0, reference)
    values["zmp_ref"] = reference["centres"]["left"][:2]
    context = fixed_context(stabilizer, values)
    tick(stabilizer, context, 10)
    state = StabilizerState.from_vector(stabilizer.get_stabilizer_state_output_port().Eval(context))
    assert state.dz > 0
    q_cmd = desired(stabilizer, context)[:NUM_JOINTS]
    # with the right sole held, the commanded left sole lies dz lower
    X_WB = held_waist(plant, q0, q_cmd, reference, "right")
    c = plant.CreateDefaultContext()
    plant.SetPositions(c, np.r_[q0[:7], q_cmd])
    X_BSl = plant.GetBodyByName("waist").EvalPoseInWorld(c).inverse().multiply(
        plant.GetFrameByName(SOLE_FRAMES["left"]).CalcPoseInWorld(c))
    p_left = X_WB.multiply(X_BSl).translation()
    assert p_left[2] - reference["X_WS"]["left"].translation()[2] == pytest.approx(-state.dz, abs=1e-9)


def test_a_capture_point_far_from_a_resting_reference_starts_the_push_feedback(plant, q0, reference):
    """Law 4's DCM feedback after a push: the CoM 8 cm/s toward +y in double support (its
    capture point about 2.3 cm out) leaves the ankles alone; at 20 cm/s (5.7 cm) both
    soles turn to press their +y edges (ankle roll < 0: the +y edge down), pushing the
    ZMP beyond the capture point, and go on doing so the next ticks while the reference
    stands still; not with ``dcm.push`` off."""
    def ankles(speed, **gains):
        """(ankle offsets, dcm_feedback mode) after 3 ticks with the CoM moving at ``speed`` m/s along +y."""
        stabilizer = Stabilizer(StabilizerGains(**gains), q0, PERIOD)
        values = consistent_inputs(q0, reference)
        values["com_velocity"] = np.array([0.0, speed, 0.0])
        context = fixed_context(stabilizer, values)
        tick(stabilizer, context, 3)
        state = StabilizerState.from_vector(stabilizer.get_stabilizer_state_output_port().Eval(context))
        return state.ankle, stabilizer.get_dcm_feedback_output_port().Eval(context)[0]
    (slow, slow_mode), (fast, fast_mode) = ankles(0.08), ankles(0.20)
    off, off_mode = ankles(0.20, dcm=DcmFeedbackGains(push=False))
    assert (slow_mode, fast_mode, off_mode) == (DCM_OFF, DCM_AFTER_PUSH, DCM_OFF)
    for s in SIDES:
        assert abs(slow[s][0]) < 1e-9
        assert fast[s][0] < -1e-4
        assert abs(off[s][0]) < 1e-9


def test_simulator_ticks_match_the_update(stabilizer, q0, reference):
    values = consistent_inputs(q0, reference)
    values["waist_rpy"] = values["waist_rpy"] + [0.02, -0.03, 0.0]
    values["zmp"] = values["zmp"] + [0.01, 0.0]
    manual = fixed_context(stabilizer, values)
    context = fixed_context(stabilizer, values)
    sim = Simulator(stabilizer, context)
    sim.Initialize()
    sim.AdvanceTo(10 * PERIOD)
    # events at t = 0, ..., 9 * PERIOD; the one at 10 * PERIOD is the next step's
    tick(stabilizer, manual, 10)
    for group in range(2):
        np.testing.assert_array_equal(context.get_discrete_state(group).value(),
                                      manual.get_discrete_state(group).value())
    assert np.all(np.isfinite(desired(stabilizer, context)))


def test_unnormalized_base_quaternion_is_accepted(stabilizer, q0, reference):
    values = consistent_inputs(q0, reference)
    values["base_pose_ref"] = np.r_[2.0 * q0[:4], q0[4:7]]
    context = fixed_context(stabilizer, values)
    tick(stabilizer, context)
    np.testing.assert_allclose(desired(stabilizer, context)[:NUM_JOINTS], q0[7:], atol=1e-9)


def test_a_jump_of_the_reference_reaches_the_joints_at_their_velocity_limit(stabilizer, q0, reference):
    """Law 6: an arm's reference jumping by 0.3 rad is commanded at 6 rad/s, the model's
    declared limit (0.03 rad per 5 ms tick), and arrives after 10 ticks."""
    values = consistent_inputs(q0, reference)
    context = fixed_context(stabilizer, values)
    tick(stabilizer, context)
    arm = JOINT_NAMES.index("r_shoulder_pitch")     # passed through from the reference
    start = desired(stabilizer, context)[arm]
    q_ref = np.array(values["q_ref"], float)
    q_ref[arm] += 0.3
    stabilizer.GetInputPort("q_ref").FixValue(context, q_ref)
    commanded = []
    for _ in range(12):
        tick(stabilizer, context)
        commanded.append(desired(stabilizer, context)[arm] - start)
    np.testing.assert_allclose(commanded[:10], 0.03 * np.arange(1, 11), atol=1e-12)
    assert commanded[10] == commanded[11] == pytest.approx(0.3, abs=1e-12)


def test_without_law_6_a_jump_of_the_reference_is_commanded_at_once(q0, reference):
    """``joint_limits`` off (the paper's method): the same 0.3 rad jump of an arm's
    reference reaches its command in one tick."""
    stabilizer = Stabilizer(StabilizerGains(joints=JointLimitGains(enabled=False)), q0, PERIOD)
    values = consistent_inputs(q0, reference)
    context = fixed_context(stabilizer, values)
    tick(stabilizer, context)
    arm = JOINT_NAMES.index("r_shoulder_pitch")
    start = desired(stabilizer, context)[arm]
    q_ref = np.array(values["q_ref"], float)
    q_ref[arm] += 0.3
    stabilizer.GetInputPort("q_ref").FixValue(context, q_ref)
    tick(stabilizer, context)
    assert desired(stabilizer, context)[arm] - start == pytest.approx(0.3, abs=1e-12)


def test_a_reference_beyond_a_joint_limit_is_commanded_at_the_limit(stabilizer, q0, reference, plant):
    """Law 6: an arm joint referenced 0.1 rad below its lower limit is commanded down to
    the limit at the joint's speed limit, and never beyond it."""
    values = consistent_inputs(q0, reference)
    context = fixed_context(stabilizer, values)
    arm = JOINT_NAMES.index("r_shoulder_pitch")      # passed through from the reference
    lower = plant.GetJointByName("r_shoulder_pitch").position_lower_limits()[0]
    q_ref = np.array(values["q_ref"], float)
    q_ref[arm] = lower - 0.1
    stabilizer.GetInputPort("q_ref").FixValue(context, q_ref)
    commanded = []
    for _ in range(200):
        tick(stabilizer, context)
        commanded.append(desired(stabilizer, context)[arm])
    assert min(commanded) == pytest.approx(lower, abs=1e-12)
    assert commanded[-1] == pytest.approx(lower, abs=1e-12)


def test_a_step_command_replaces_the_laws_poses_and_yields_and_feeds_forward_the_legs_it_names(q0, reference):
    """The Stabilizer turns a step command into joints: the commanded soles through its
    IK, the named leg moved its fraction toward the measured joints, the other leg's
    velocity its command's rate; without a command, the laws' own poses."""
    stabilizer = Stabilizer(StabilizerGains(joints=JointLimitGains(enabled=False)), q0, PERIOD)
    values = consistent_inputs(q0, reference)
    context = fixed_context(stabilizer, values)
    tick(stabilizer, context)
    poses = stabilizer.get_modified_poses_output_port().Eval(context)
    laws_only = desired(stabilizer, context)[:NUM_JOINTS].copy()
    soles = dict(poses.soles)
    p_left, R_left = soles["left"]
    soles["left"] = (p_left + np.array([0.0, 0.0, 0.03]), R_left)   # the left sole 3 cm up
    q_measured = q0[7:] + 0.1
    stabilizer.GetInputPort("joint_positions").FixValue(context, q_measured)
    stabilizer.get_step_command_input_port().FixValue(context, AbstractValue.Make(StepCommand(
        p_B=poses.p_B, soles=soles, yield_side="right", yield_fraction=0.5, feedforward_side="left")))
    previous = desired(stabilizer, context)[:NUM_JOINTS].copy()
    tick(stabilizer, context)
    q_cmd, v_cmd = desired(stabilizer, context)[:NUM_JOINTS], desired(stabilizer, context)[NUM_JOINTS:]
    left, right = LEG_SLICES["left"], LEG_SLICES["right"]
    assert q_cmd[left][3] > laws_only[left][3] + 0.05, "the left knee bends to lift its sole"
    np.testing.assert_allclose(q_cmd[right], laws_only[right] + 0.5 * (q_measured[right] - laws_only[right]),
                               atol=1e-6)
    np.testing.assert_allclose(v_cmd[left], (q_cmd[left] - previous[left]) / PERIOD)
    np.testing.assert_array_equal(v_cmd[right], 0.0)


@pytest.mark.parametrize("at_once", [False, True])
def test_a_crossed_legs_yield_releases_its_lag_past_the_rate_limit(q0, reference, plant, at_once):
    """Law 6 and the landing yield: with the right leg measured 0.3 rad from its command,
    a yield of 0.5 moves the command at most the joint's rate limit toward it in a tick;
    a crossed leg's yield (``yield_at_once``) acts after the rate limit and moves it half
    the way at once (capture_step.yields_at_once), never past a position limit."""
    gains = StabilizerGains()
    stabilizer = Stabilizer(gains, q0, PERIOD)
    values = consistent_inputs(q0, reference)
    context = fixed_context(stabilizer, values)
    tick(stabilizer, context)
    poses = stabilizer.get_modified_poses_output_port().Eval(context)
    right = LEG_SLICES["right"]
    previous = desired(stabilizer, context)[:NUM_JOINTS].copy()
    q_measured = np.array(values["q_ref"], float)
    q_measured[right] = previous[right] - 0.3
    stabilizer.GetInputPort("joint_positions").FixValue(context, q_measured)
    stabilizer.get_step_command_input_port().FixValue(context, AbstractValue.Make(StepCommand(
        p_B=poses.p_B, soles=dict(poses.soles), yield_side="right", yield_fraction=0.5, yield_at_once=at_once)))
    tick(stabilizer, context)
    step = desired(stabilizer, context)[:NUM_JOINTS][right] - previous[right]
    rate_bound = gains.joints.speed_fraction * joint_velocity_limits(plant)[right] * PERIOD
    lower, upper = joint_position_limits(plant)
    q_cmd = desired(stabilizer, context)[:NUM_JOINTS][right]
    assert np.all(q_cmd >= lower[right] - 1e-12) and np.all(q_cmd <= upper[right] + 1e-12)
    if at_once:
        assert np.all(step < -0.1), "half of the 0.3 rad lag released in one tick"
        assert np.all(-step > 3.0 * rate_bound)
    else:
        np.testing.assert_array_less(np.abs(step), rate_bound + 1e-9)
