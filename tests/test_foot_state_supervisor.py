"""FootStateSupervisor LeafSystem: ports, initial outputs, ticks equal to the machine's, and
its landing speed in the closed loop."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.supervision.foot_state_machine import (
    NUM_TWISTS,
    FootStateMachine,
    SupervisorInputs,
    SupervisorParams,
    SupervisorReason,
    SupportState,
    sole_centre,
)
from systems.stepping.capture_step import CaptureStepState
from systems.supervision.foot_state_supervisor import FootStateSupervisor

DT = 0.005
PARAMS = SupervisorParams()
SOLES = np.array([0.0, 0.095, 0.0, 0.0, 0.05, -0.095, 0.0, 0.1])  # left, right [x, y, z, yaw]
R_REF_INITIAL = np.array([0.04, 0.0, 0.78])
RIGHT_VZ = 6 * 4 + 5
RIGHT_VX = 6 * 4 + 3
LEFT_VX = 6 * 5 + 3

INPUT_SIZES = {"operator_twists": 36, "return_to_cs": 1, "foot_normal_forces": 2,
               "zmp": 2, "sole_poses": 8, "reanchor": 41, "capture_step_state": CaptureStepState.SIZE,
               "twist_scale": 6, "momentum_at_limit": 1}
OUTPUT_SIZES = {"support_state": 1, "r_ref": 3, "gated_twists": 36, "support_feet": 2,
                "reason": 1, "balance_factor": 1}


def fix_inputs(system, context, twists, return_to_cs, forces, zmp, soles=SOLES):
    system.get_operator_twists_input_port().FixValue(context, twists)
    system.get_return_to_cs_input_port().FixValue(context, [return_to_cs])
    system.get_foot_normal_forces_input_port().FixValue(context, forces)
    system.get_zmp_input_port().FixValue(context, zmp)
    system.get_sole_poses_input_port().FixValue(context, soles)


def machine_inputs(twists, return_to_cs, forces, zmp, soles=SOLES):
    return SupervisorInputs(twists=np.asarray(twists, float), return_to_cs=return_to_cs > 0.5,
                            fz_l=forces[0], fz_r=forces[1], zmp=np.asarray(zmp, float),
                            left_sole=soles[:4], right_sole=soles[4:])


def outputs_of(system, context):
    return {name: system.GetOutputPort(name).Eval(context).copy() for name in OUTPUT_SIZES}


def assert_outputs_match(system_out, machine_out):
    assert system_out["support_state"][0] == float(machine_out.state)
    np.testing.assert_array_equal(system_out["r_ref"], machine_out.r_ref)
    np.testing.assert_array_equal(system_out["gated_twists"], machine_out.gated_twists)
    np.testing.assert_array_equal(
        system_out["support_feet"],
        [float(machine_out.left_is_support), float(machine_out.right_is_support)])
    assert system_out["reason"][0] == float(machine_out.reason)


def scripted_step(k):
    """Inputs of tick k of a stepping scenario: shift right, lift right, move, touch down, CS."""
    twists = np.zeros(NUM_TWISTS)
    twists[0] = 0.1  # the head turns all along
    forces, zmp, return_to_cs = [290.0, 290.0], [0.03, 0.0], 0.0
    if k < 100:  # press the right foot down: CS -> RBS, r_ref toward the right sole
        twists[RIGHT_VZ] = -0.05
    elif k < 1400:  # back to CS (T10), then a right lift: LBS, r_ref left, LS once unloaded
        twists[RIGHT_VZ] = 0.05
        twists[LEFT_VX] = 0.02  # refused while both feet support, then as the LS support
        return_to_cs = 1.0 if k < 110 else 0.0
        forces = [560.0, 20.0] if k > 900 else [290.0, 290.0]
        zmp = [0.0125, 0.085]
    elif k < 1500:  # LS: the free right foot moves forward
        twists[RIGHT_VX] = 0.05
        forces = [560.0, 0.0]
        zmp = [0.0125, 0.085]
        return_to_cs = 1.0 if k < 1410 else 0.0  # refused: right foot is free
    else:  # put the right foot down until it carries the threshold
        twists[RIGHT_VZ] = -0.02
        forces = [560.0 - (k - 1500), float(k - 1500)]
        zmp = [0.0125, 0.085]
    return twists, return_to_cs, forces, zmp


def test_ports_are_named_sized_and_kept():
    system = FootStateSupervisor(PARAMS, R_REF_INITIAL)
    assert system.num_input_ports() == len(INPUT_SIZES) + 1   # and the abstract reference_kinematics
    assert system.get_reference_kinematics_input_port().get_name() == "reference_kinematics"
    assert system.num_output_ports() == len(OUTPUT_SIZES)
    for name, size in INPUT_SIZES.items():
        port = getattr(system, f"get_{name}_input_port")()
        assert port.get_name() == name and port.size() == size
        assert port.get_index() == system.GetInputPort(name).get_index()
    for name, size in OUTPUT_SIZES.items():
        port = getattr(system, f"get_{name}_output_port")()
        assert port.get_name() == name and port.size() == size
        assert port.get_index() == system.GetOutputPort(name).get_index()
    period = system.GetUniquePeriodicDiscreteUpdateAttribute()
    assert period.period_sec() == DT and period.offset_sec() == 0.0


@pytest.mark.parametrize("state, feet", [(SupportState.CS, [1.0, 1.0]),
                                         (SupportState.LS, [1.0, 0.0]),
                                         (SupportState.RS, [0.0, 1.0])])
def test_outputs_before_the_first_tick_are_the_initial_values(state, feet):
    system = FootStateSupervisor(PARAMS, R_REF_INITIAL, state)
    context = system.CreateDefaultContext()
    out = outputs_of(system, context)  # no input is needed: outputs copy the state
    assert out["support_state"][0] == float(state)
    np.testing.assert_array_equal(out["r_ref"], R_REF_INITIAL)
    np.testing.assert_array_equal(out["gated_twists"], np.zeros(NUM_TWISTS))
    np.testing.assert_array_equal(out["support_feet"], feet)
    assert out["reason"][0] == float(SupervisorReason.NONE)


def test_forced_updates_follow_the_machine_through_a_stepping_scenario():
    system = FootStateSupervisor(PARAMS, R_REF_INITIAL)
    context = system.CreateDefaultContext()
    machine = FootStateMachine(PARAMS, R_REF_INITIAL)
    discrete = system.AllocateDiscreteVariables()
    visited = []
    for k in range(1600):
        twists, return_to_cs, forces, zmp = scripted_step(k)
        fix_inputs(system, context, twists, return_to_cs, forces, zmp)
        system.CalcForcedDiscreteVariableUpdate(context, discrete)
        context.SetDiscreteState(discrete)
        expected = machine.step(machine_inputs(twists, return_to_cs, forces, zmp), DT)
        out = outputs_of(system, context)
        assert_outputs_match(out, expected)
        if not visited or visited[-1] != expected.state:
            visited.append(expected.state)
    # The scenario really steps: CS -> RBS -> CS -> LBS -> LS -> LBS.
    assert visited == [SupportState.RBS, SupportState.CS, SupportState.LBS, SupportState.LS,
                       SupportState.LBS]


def test_simulator_ticks_every_period():
    system = FootStateSupervisor(PARAMS, R_REF_INITIAL)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    twists = np.zeros(NUM_TWISTS)
    twists[RIGHT_VZ] = 0.05  # right lift: CS -> LBS, r_ref toward the left sole
    fix_inputs(system, context, twists, 0.0, [290.0, 290.0], [0.03, 0.0])
    machine = FootStateMachine(PARAMS, R_REF_INITIAL)
    n = 40
    simulator.AdvanceTo(n * DT)  # periodic updates at t = 0, DT, ..., (n - 1) DT
    for _ in range(n):
        expected = machine.step(machine_inputs(twists, 0.0, [290.0, 290.0], [0.03, 0.0]), DT)
    out = outputs_of(system, context)
    assert_outputs_match(out, expected)
    assert out["support_state"][0] == float(SupportState.LBS)
    assert out["reason"][0] == float(SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_LEFT_CENTRE)


@pytest.mark.parametrize("value, expected", [(0.4, SupportState.LBS), (0.6, SupportState.CS)])
def test_return_to_cs_is_requested_above_one_half(value, expected):
    system = FootStateSupervisor(PARAMS, [0.0125, 0.085, 0.78], SupportState.LBS)
    context = system.CreateDefaultContext()
    fix_inputs(system, context, np.zeros(NUM_TWISTS), value, [290.0, 290.0], [0.03, 0.0],
               soles=np.array([0.0, 0.095, 0.0, 0.0, 0.0, -0.095, 0.0, 0.0]))
    discrete = system.AllocateDiscreteVariables()
    system.CalcForcedDiscreteVariableUpdate(context, discrete)
    context.SetDiscreteState(discrete)
    assert system.get_support_state_output_port().Eval(context)[0] == float(expected)


# --- closed loop: the landing speed makes a full-lever touchdown soft ------------

def _drive_right_foot(lever, end: float, *, supervisor: dict, foot_adjustment: bool = True):
    """experiment1 (LS, right foot 3 cm up) with the right foot driven at ``lever`` from 1 s
    to ``end`` s, 0.5 s more simulated, the ``supervisor`` fields set."""
    from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
    from diagrams.scenario import load_scenario
    from systems.operator.joystick import OperatorEntry
    scenario = load_scenario("experiment1")
    scenario.operator = [OperatorEntry(start=1.0, end=end, target="right_foot", mode="translate", lever=lever)]
    scenario.duration = end + 0.5
    for name, value in supervisor.items():
        setattr(scenario.supervisor, name, value)
    scenario.stabilizer.foot.enabled = foot_adjustment
    return simulate(MakeHumanoidDiagram(scenario))


def _full_lever_touchdown(landing_height: float, foot_adjustment: bool = True):
    """The right foot pressed down at full lever."""
    result = _drive_right_foot([0.0, 0.0, -1.0], 4.0, supervisor={"landing_height": landing_height},
                               foot_adjustment=foot_adjustment)
    assert not result.fell, result.fall_reason
    log = result.log
    contact = np.flatnonzero((log["t"] > 1.0) & (log["fz_r"] > 1.0))[0]
    return log, contact


@pytest.fixture(scope="module")
def touchdowns():
    return {"limited": _full_lever_touchdown(PARAMS.landing_height), "unlimited": _full_lever_touchdown(0.0),
            "stiff": _full_lever_touchdown(PARAMS.landing_height, foot_adjustment=False)}


@pytest.mark.slow
def test_full_lever_touchdown_is_soft_and_stays_down(touchdowns):
    log, contact = touchdowns["limited"]
    fz = log["fz_r"][contact:]
    assert fz[0] < 40.0                         # the first tick on the ground: about 15 N
    assert np.max(np.abs(np.diff(fz))) < 40.0   # the load builds up, no jump
    assert np.min(fz) > 5.0                      # and the foot never leaves the ground again
    states = log["support_state"]
    assert "LBS" in set(states[contact:])        # Transition 5 still comes
    assert states[-1] == "LBS"
    slowed = log["supervisor_reason"][contact - 60:contact]
    assert any(r.startswith("touchdown: free foot slowed") for r in slowed)


@pytest.mark.slow
def test_without_foot_adjustment_the_slow_foot_still_bounces(touchdowns):
    """The stabilizer's free-foot yield (foot adjustment) is what keeps the load growing
    slowly after contact; a stiff foot landing at the same speed loads faster, peaks
    higher and lets go of the ground again."""
    soft, contact = touchdowns["limited"]
    stiff, stiff_contact = touchdowns["stiff"]
    assert abs(stiff_contact - contact) <= 2                      # same approach
    assert np.max(stiff["fz_r"][stiff_contact:]) > 1.2 * np.max(soft["fz_r"][contact:])
    assert np.min(stiff["fz_r"][stiff_contact:]) < 1.0


@pytest.mark.slow
def test_without_the_landing_speed_the_foot_hits_and_bounces(touchdowns):
    log, contact = touchdowns["unlimited"]
    fz = log["fz_r"][contact:]
    assert fz[0] > 150.0                         # 5 cm/s into stiff ground in one 5 ms tick
    assert np.min(fz[:100]) < 1.0                # and it bounces off within 0.5 s


# --- closed loop: the free foot is held off the support foot ---------------------

def _drive_right_foot_inward(foot_clearance: float):
    """The right foot driven toward the left one at full lever for 2 s."""
    from systems.supervision.foot_state_machine import sole_gap
    result = _drive_right_foot([0.0, 1.0, 0.0], 3.0, supervisor={"foot_clearance": foot_clearance})
    log = result.log
    poses = lambda key: np.c_[log[key], log[f"rpy_{key[2]}_sole"][:, 2]]  # noqa: E731
    gaps = np.array([sole_gap(r, "right", l, "left")[0]
                     for r, l in zip(poses("p_r_sole"), poses("p_l_sole"))])
    return result, gaps


@pytest.mark.slow
def test_the_free_foot_stops_short_of_the_support_foot():
    result, gaps = _drive_right_foot_inward(PARAMS.foot_clearance)
    assert not result.fell
    assert gaps[0] == pytest.approx(0.03, abs=0.002)
    assert np.min(gaps) > 0.8 * PARAMS.foot_clearance        # stopped near 10 mm
    assert np.min(gaps) < 1.5 * PARAMS.foot_clearance        # but did come in that far
    t = result.log["t"]
    held = result.log["supervisor_reason"][(t > 2.0) & (t < 3.0)]   # still pressing inward
    assert all(r.startswith("free foot held off the support foot") for r in held)
    assert np.all(result.log["support_state"] == "LS")


@pytest.mark.slow
def test_without_clearance_the_free_sole_is_driven_over_the_support_sole():
    result, gaps = _drive_right_foot_inward(0.0)
    assert np.min(gaps) < 0.0                                 # the soles overlap in plan view


def test_a_reanchor_request_puts_both_feet_down_with_r_ref_at_its_com():
    """After a capture step the stabilizer hands over the new stance: from LS the machine
    goes to the xBS of the foot nearer the CoM, r_ref on the new sole segment at the CoM,
    once per request count."""
    system = FootStateSupervisor(PARAMS, R_REF_INITIAL, initial_state=SupportState.LS)
    context = system.CreateDefaultContext()
    stepped = np.array([0.0, 0.095, 0.0, 0.0, 0.35, 0.08, 0.0, 0.0])   # right foot ahead, in line
    fix_inputs(system, context, np.zeros(36), 0.0, [300.0, 270.0], [0.2, 0.09], soles=stepped)
    c_l, c_r = sole_centre(stepped[:4], "left"), sole_centre(stepped[4:], "right")
    com = np.r_[c_l + 0.6 * (c_r - c_l), 0.76]
    request = np.zeros(41)
    request[0], request[-3:] = 1.0, com
    system.get_reanchor_input_port().FixValue(context, request)
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    out = outputs_of(system, context)
    assert out["support_state"][0] == float(SupportState.RBS), "the CoM is nearer the right sole"
    np.testing.assert_allclose(out["r_ref"][:2], com[:2], atol=1e-9)
    np.testing.assert_array_equal(out["support_feet"], [1.0, 1.0])
    # the same count again changes nothing: the operator's commands are back in charge
    twists = np.zeros(36)
    twists[RIGHT_VZ] = 0.03
    fix_inputs(system, context, twists, 0.0, [300.0, 270.0], [0.2, 0.09], soles=stepped)
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    assert np.linalg.norm(outputs_of(system, context)["r_ref"][:2] - com[:2]) > 1e-5


def test_while_a_capture_step_swings_a_foot_the_support_state_names_the_foot_that_carries():
    """CS, then a capture step swings the right foot (LS shown, both feet still the machine's
    support), its crossover's follow-up swings the left foot (RS shown), and once landed the
    held state (CS) shows again."""
    from systems.stepping import capture_step as capture
    system = FootStateSupervisor(PARAMS, R_REF_INITIAL, initial_state=SupportState.CS)
    context = system.CreateDefaultContext()
    fix_inputs(system, context, np.zeros(36), 0.0, [580.0, 0.0], [0.0, 0.09])
    system.get_capture_step_state_input_port().FixValue(context, CaptureStepState().to_vector())
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))   # the first tick
    expected = ((CaptureStepState(phase=capture.SWING, side=1), SupportState.LS),
                (CaptureStepState(phase=capture.LANDED, side=1, follow=1), SupportState.RS),
                (CaptureStepState(phase=capture.LANDED, side=1, follow=2), SupportState.CS),
                (CaptureStepState(phase=capture.SWING, side=0), SupportState.RS))
    for step, shown in expected:
        system.get_capture_step_state_input_port().FixValue(context, step.to_vector())
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
        out = outputs_of(system, context)
        assert out["support_state"][0] == float(shown)
        assert out["reason"][0] == float(SupervisorReason.CAPTURE_STEP)
        np.testing.assert_array_equal(out["support_feet"], [1.0, 1.0])   # the stabilizer owns the legs
    system.get_capture_step_state_input_port().FixValue(context, CaptureStepState().to_vector())
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    assert outputs_of(system, context)["support_state"][0] == float(SupportState.CS)


def test_a_free_foot_that_meets_the_ground_unasked_is_held_and_is_no_touchdown():
    """LS, the right foot 2 cm up (reference) but carrying 120 N and driven forward and
    tilted: the governor holds it (no twist passes), the reason says so, the state stays LS;
    the same load with a down command is the touchdown the operator asked for (LBS)."""
    from pydrake.common.value import AbstractValue
    from pydrake.math import RigidTransform
    from systems.supervision.command_governor import CommandGovernor, GovernorLimits
    from systems.humanoid_model import sole_corners
    from systems.motion.rmc_motion_generator import ReferenceKinematics
    governor = CommandGovernor(GovernorLimits(), {"right": [0, -0.21, 0.42], "left": [0, 0.21, 0.42]},
                               {s: sole_corners(s) for s in ("left", "right")})
    system = FootStateSupervisor(PARAMS, R_REF_INITIAL, initial_state=SupportState.LS, governor=governor)
    context = system.CreateDefaultContext()
    kin = ReferenceKinematics(X_WB=RigidTransform([0.0, 0.0, 0.73]), X_WHead=RigidTransform([0.0, 0.0, 1.23]),
                              X_WHands={"right": RigidTransform([0.27, -0.29, 0.64]),
                                        "left": RigidTransform([0.27, 0.29, 0.64])},
                              X_WSoles={"left": RigidTransform([0.0, 0.095, 0.0]),
                                        "right": RigidTransform([0.0, -0.095, 0.02])})
    system.get_reference_kinematics_input_port().FixValue(context, AbstractValue.Make(kin))
    soles = np.array([0.0, 0.095, 0.0, 0.0, 0.0, -0.095, 0.02, 0.0])
    twists = np.zeros(NUM_TWISTS)
    twists[RIGHT_VX] = 0.03
    twists[6 * 4 + 1] = 0.1          # pitch the right sole
    for _ in range(3):
        fix_inputs(system, context, twists, 0.0, [470.0, 120.0], [0.01, 0.105], soles=soles)
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    out = outputs_of(system, context)
    assert out["support_state"][0] == float(SupportState.LS)
    assert not out["gated_twists"][6 * 4:6 * 5].any()
    assert out["reason"][0] == float(SupervisorReason.FREE_FOOT_UNEXPECTED_CONTACT)
    twists[RIGHT_VZ] = -0.01          # now the operator puts it down
    fix_inputs(system, context, twists, 0.0, [470.0, 120.0], [0.01, 0.105], soles=soles)
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
    assert outputs_of(system, context)["support_state"][0] == float(SupportState.LBS)
