"""Transitions 1-10, refusals and invariants of the section III-B state machine."""

import collections
import dataclasses
import math

import numpy as np
import pytest

from systems.supervision.foot_state_machine import (
    NUM_TWISTS,
    REASON_TEXT,
    TARGETS,
    FootStateMachine,
    SupervisorInputs,
    SupervisorParams,
    SupervisorReason,
    SupportState,
    point_in_sole,
    sole_centre,
    sole_gap,
)

DT = 0.005
PARAMS = SupervisorParams()
COM_HEIGHT = 0.78
LEFT_SOLE = np.array([0.0, 0.095, 0.0, 0.0])
RIGHT_SOLE = np.array([0.0, -0.095, 0.0, 0.0])
C_L = np.array([0.0125, 0.085])  # left sole centre in W
C_R = np.array([0.0125, -0.085])  # right sole centre in W
MIDDLE = 0.5 * (C_L + C_R)
LENGTH = 0.17
LOADED = 290.0  # N, a foot carrying about half the robot
UNLOADED = 0.0
FULL = 0.05  # m/s, a full lever deflection (FootStateMachine's default max_linear_speed)
STEP_FULL = PARAMS.com_shift_speed * DT  # m of r_ref per tick at a full command
FOOT_SIDE = {"left": 5, "right": 4}  # index of the foot in TARGETS


def twist(**components):
    """36-vector with e.g. right_foot_vz=0.05, head_wx=0.1."""
    names = ("wx", "wy", "wz", "vx", "vy", "vz")
    v = np.zeros(NUM_TWISTS)
    for key, value in components.items():
        target, comp = key.rsplit("_", 1)
        v[6 * TARGETS.index(target) + names.index(comp)] = value
    return v


def inputs(twists=None, *, return_to_cs=False, fz_l=LOADED, fz_r=LOADED, zmp=None,
           left_sole=LEFT_SOLE, right_sole=RIGHT_SOLE):
    return SupervisorInputs(
        twists=np.zeros(NUM_TWISTS) if twists is None else twists,
        return_to_cs=return_to_cs, fz_l=fz_l, fz_r=fz_r,
        zmp=np.array(MIDDLE if zmp is None else zmp, float),
        left_sole=np.asarray(left_sole, float), right_sole=np.asarray(right_sole, float))


def machine_at(state, point_xy):
    """A machine initialised (one idle tick) with r_ref at point_xy in state."""
    m = FootStateMachine(PARAMS, [*point_xy, COM_HEIGHT], state)
    idle = inputs(fz_r=UNLOADED if state == SupportState.LS else LOADED,
                  fz_l=UNLOADED if state == SupportState.RS else LOADED)
    out = m.step(idle, DT)
    assert out.state == state
    return m


def foot(out, name):
    k = FOOT_SIDE[name]
    return out.gated_twists[6 * k:6 * k + 6]


def assert_feet_zero(out):
    assert np.all(foot(out, "left") == 0.0) and np.all(foot(out, "right") == 0.0)


# --- parameters and geometry -------------------------------------------------

@pytest.mark.parametrize("field, value, allowed", [
    ("force_threshold", 0.0, r"\(0, inf\) N"), ("force_threshold", -5.0, r"\(0, inf\) N"),
    ("force_threshold", math.inf, r"\(0, inf\) N"), ("force_threshold", math.nan, r"\(0, inf\) N"),
    ("zmp_margin", -0.001, r"\[0, 0.07\) m"), ("zmp_margin", 0.07, r"\[0, 0.07\) m"),
    ("com_shift_speed", 0.0, r"\(0, inf\) m/s"), ("centre_tolerance", 0.0, r"\(0, inf\) m"),
    ("command_deadband", -1e-6, r"\[0, 0.01\) m/s"), ("command_deadband", 0.05, r"\[0, 0.01\) m/s"),
    ("landing_speed", 0.0, r"\(0, inf\) m/s"), ("landing_height", -0.001, r"\[0, inf\) m"),
    ("initial_state", "LLS", "one of CS, LBS, LS, RBS, RS")])
def test_params_rejected_with_field_name_and_what_is_allowed(field, value, allowed):
    with pytest.raises(ValueError, match=rf"^supervisor\.{field}: .* is not allowed; must be (in )?{allowed}"):
        SupervisorParams(**{field: value})


def test_sole_centre_and_polygon_follow_pose_and_yaw():
    np.testing.assert_allclose(sole_centre(LEFT_SOLE, "left"), C_L)
    np.testing.assert_allclose(sole_centre(RIGHT_SOLE, "right"), C_R)
    yawed = [1.0, 2.0, 0.0, math.pi / 2]  # x_sole along +y_W, y_sole along -x_W
    np.testing.assert_allclose(sole_centre(yawed, "left"), [1.0 + 0.01, 2.0 + 0.0125])
    # Toe of the yawed left sole lies at +0.135 m along +y_W.
    assert point_in_sole([1.0, 2.0 + 0.134], yawed, "left", 0.0)
    assert not point_in_sole([1.0, 2.0 + 0.134], yawed, "left", 0.01)
    assert not point_in_sole([1.0 + 0.134, 2.0], yawed, "left", 0.0)
    # Left sole reaches 0.08 m inward (-y), the right sole 0.08 m inward (+y).
    assert point_in_sole([0.0, 0.095 - 0.075], LEFT_SOLE, "left", 0.0)
    assert not point_in_sole([0.0, 0.095 + 0.065], LEFT_SOLE, "left", 0.0)
    assert point_in_sole([0.0, -0.095 + 0.075], RIGHT_SOLE, "right", 0.0)
    assert not point_in_sole([math.nan, 0.0], LEFT_SOLE, "left", 0.0)


def test_initial_r_ref_is_projected_onto_segment_and_z_held():
    m = FootStateMachine(PARAMS, [0.3, 0.0425, COM_HEIGHT], SupportState.LBS)
    out = m.step(inputs(), DT)
    np.testing.assert_allclose(out.r_ref, [0.0125, 0.0425, COM_HEIGHT])
    assert m.s == pytest.approx(0.25)
    # In LS r_ref starts at the support sole centre whatever it was given.
    m = FootStateMachine(PARAMS, [*MIDDLE, COM_HEIGHT], SupportState.LS)
    out = m.step(inputs(fz_r=UNLOADED), DT)
    np.testing.assert_allclose(out.r_ref, [*C_L, COM_HEIGHT])


# --- CS and transitions 1, 2, 9 ----------------------------------------------

@pytest.mark.parametrize("command, expected, toward, reason", [
    (dict(right_foot_vz=+0.5 * FULL), SupportState.LBS, C_L,  # T1: right lift
     SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_LEFT_CENTRE),
    (dict(left_foot_vz=-0.5 * FULL), SupportState.LBS, C_L,  # T1: left press
     SupervisorReason.NONE),
    (dict(right_foot_vz=-0.5 * FULL), SupportState.RBS, C_R,  # T2: right press
     SupervisorReason.NONE),
    (dict(left_foot_vz=+0.5 * FULL), SupportState.RBS, C_R,  # T2: left lift
     SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_RIGHT_CENTRE),
])
def test_cs_first_z_command_picks_side_and_moves_r_ref(command, expected, toward, reason):
    m = machine_at(SupportState.CS, MIDDLE)
    unit = (toward - MIDDLE) / np.linalg.norm(toward - MIDDLE)
    previous = m.r_ref
    for _ in range(20):
        out = m.step(inputs(twist(**command)), DT)
        assert out.state == expected
        assert out.reason == reason
        assert_feet_zero(out)
        assert out.left_is_support and out.right_is_support
        step = out.r_ref - previous
        # Half a lever deflection: half of com_shift_speed, toward the chosen sole.
        np.testing.assert_allclose(step[:2], 0.5 * STEP_FULL * unit, atol=1e-12)
        assert step[2] == 0.0
        previous = out.r_ref


def test_cs_refuses_foot_xy_and_rotation():
    m = machine_at(SupportState.CS, MIDDLE)
    out = m.step(inputs(twist(left_foot_vx=0.05, left_foot_wz=0.1)), DT)
    assert out.state == SupportState.CS
    assert out.reason == SupervisorReason.LEFT_FOOT_MOTION_REFUSED_BOTH_SUPPORT
    assert_feet_zero(out)
    np.testing.assert_allclose(out.r_ref[:2], MIDDLE)
    out = m.step(inputs(twist(right_foot_vy=-0.05)), DT)
    assert out.reason == SupervisorReason.RIGHT_FOOT_MOTION_REFUSED_BOTH_SUPPORT
    assert REASON_TEXT[out.reason] == out.detail
    assert "refused" in out.detail


def test_cs_cancelling_z_commands_choose_no_side():
    m = machine_at(SupportState.CS, MIDDLE)
    out = m.step(inputs(twist(left_foot_vz=-0.02, right_foot_vz=-0.02)), DT)
    assert out.state == SupportState.CS
    assert out.reason == SupervisorReason.FOOT_Z_COMMANDS_CANCEL
    np.testing.assert_allclose(out.r_ref[:2], MIDDLE)


def test_commands_below_deadband_do_nothing():
    m = machine_at(SupportState.CS, MIDDLE)
    tiny = 0.5 * PARAMS.command_deadband
    out = m.step(inputs(twist(right_foot_vz=tiny, left_foot_vx=tiny)), DT)
    assert out.state == SupportState.CS and out.reason == SupervisorReason.NONE
    np.testing.assert_allclose(out.r_ref[:2], MIDDLE)


def test_t9_speed_saturates_at_full_command_and_r_ref_stays_on_segment():
    m = machine_at(SupportState.LBS, MIDDLE)
    out = m.step(inputs(twist(right_foot_vz=-3.0 * FULL)), DT)  # beyond full deflection
    np.testing.assert_allclose(out.r_ref[:2], MIDDLE + [0.0, -STEP_FULL], atol=1e-12)
    for _ in range(2000):  # long press: r_ref stops at the right sole centre
        out = m.step(inputs(twist(right_foot_vz=-FULL)), DT)
        assert out.state == SupportState.LBS  # xBS holds anywhere on the segment
        assert_feet_zero(out)
    np.testing.assert_allclose(out.r_ref, [*C_R, COM_HEIGHT], atol=1e-12)
    assert m.s == 1.0


def test_t9_segment_endpoints_follow_measured_soles():
    m = machine_at(SupportState.LBS, MIDDLE)  # s = 0.5
    moved_right = RIGHT_SOLE + [0.2, -0.05, 0.0, 0.0]  # right foot forward, as in Exp. 2
    out = m.step(inputs(right_sole=moved_right), DT)
    np.testing.assert_allclose(out.r_ref[:2], 0.5 * (C_L + C_R + [0.2, -0.05]))


# --- LBS -> LS (T3) and RBS -> RS (T6) ----------------------------------------

def test_t3_happens_on_the_first_tick_all_conditions_hold():
    m = machine_at(SupportState.CS, MIDDLE)
    lift = twist(right_foot_vz=FULL)
    zmp = C_L  # ZMP already over the left sole centre, right foot unloaded
    ticks = 0
    while True:
        out = m.step(inputs(lift, fz_r=UNLOADED, zmp=zmp), DT)
        ticks += 1
        distance = np.linalg.norm(out.r_ref[:2] - C_L)
        if distance > PARAMS.centre_tolerance:
            assert out.state == SupportState.LBS
            assert out.reason == SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_LEFT_CENTRE
            assert out.detail.startswith("lift waits: r_ref not yet at left sole centre")
            assert_feet_zero(out)
        else:
            break
    assert out.state == SupportState.LS
    assert ticks == math.ceil((0.5 * LENGTH - PARAMS.centre_tolerance) / STEP_FULL - 1e-9)
    np.testing.assert_array_equal(foot(out, "right"), lift[24:30])  # lift released this tick
    assert np.all(foot(out, "left") == 0.0)
    assert out.left_is_support and not out.right_is_support
    # In LS r_ref converges to the left sole centre within tolerance / speed.
    for _ in range(math.ceil(PARAMS.centre_tolerance / STEP_FULL) + 1):
        out = m.step(inputs(lift, fz_r=UNLOADED, zmp=zmp), DT)
    np.testing.assert_allclose(out.r_ref[:2], C_L, atol=1e-12)


def test_t3_waits_for_zmp_inside_left_sole_margin():
    m = machine_at(SupportState.LBS, C_L)
    lift = twist(right_foot_vz=FULL)
    edge = [0.135 - 0.005, 0.095]  # inside the sole but within the 1 cm margin
    for _ in range(50):
        out = m.step(inputs(lift, fz_r=UNLOADED, zmp=edge), DT)
        assert out.state == SupportState.LBS
        assert out.reason == SupervisorReason.LIFT_WAITS_ZMP_OUTSIDE_LEFT_SOLE
        assert_feet_zero(out)
    out = m.step(inputs(lift, fz_r=UNLOADED, zmp=[0.135 - 0.011, 0.095]), DT)
    assert out.state == SupportState.LS and out.reason == SupervisorReason.NONE


def test_t3_loaded_right_foot_never_lifts():
    m = machine_at(SupportState.LBS, C_L)
    lift = twist(right_foot_vz=FULL)
    for _ in range(1000):
        out = m.step(inputs(lift, fz_r=123.0, zmp=C_L), DT)
        assert out.state == SupportState.LBS
        assert out.reason == SupervisorReason.LIFT_WAITS_RIGHT_FOOT_LOADED
        assert out.detail == "lift waits: right foot still loaded (fz_r=123 N >= 50 N)"
        assert_feet_zero(out)
    out = m.step(inputs(lift, fz_r=PARAMS.force_threshold, zmp=C_L), DT)
    assert out.state == SupportState.LBS  # exactly at the threshold is still loaded
    out = m.step(inputs(lift, fz_r=49.9, zmp=C_L), DT)
    assert out.state == SupportState.LS


def test_t3_needs_a_continuing_lift_command():
    m = machine_at(SupportState.LBS, C_L)
    for _ in range(20):
        out = m.step(inputs(fz_r=UNLOADED, zmp=C_L), DT)
        assert out.state == SupportState.LBS and out.reason == SupervisorReason.NONE
    out = m.step(inputs(twist(right_foot_vz=-FULL), fz_r=UNLOADED, zmp=C_L), DT)
    assert out.state == SupportState.LBS


def test_lift_wait_reasons_are_reported_in_order():
    m = machine_at(SupportState.LBS, MIDDLE)
    lift = twist(right_foot_vz=FULL)
    out = m.step(inputs(lift, fz_r=LOADED, zmp=[5.0, 5.0]), DT)
    assert out.reason == SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_LEFT_CENTRE
    m = machine_at(SupportState.LBS, C_L)
    out = m.step(inputs(lift, fz_r=LOADED, zmp=[5.0, 5.0]), DT)
    assert out.reason == SupervisorReason.LIFT_WAITS_ZMP_OUTSIDE_LEFT_SOLE
    out = m.step(inputs(lift, fz_r=LOADED, zmp=C_L), DT)
    assert out.reason == SupervisorReason.LIFT_WAITS_RIGHT_FOOT_LOADED


def test_t3_nan_measurements_never_release_a_foot():
    m = machine_at(SupportState.LBS, C_L)
    lift = twist(right_foot_vz=FULL)
    out = m.step(inputs(lift, fz_r=math.nan, zmp=C_L), DT)
    assert out.state == SupportState.LBS
    assert out.reason == SupervisorReason.LIFT_WAITS_RIGHT_FOOT_LOADED
    out = m.step(inputs(lift, fz_r=UNLOADED, zmp=[math.nan, math.nan]), DT)
    assert out.reason == SupervisorReason.LIFT_WAITS_ZMP_OUTSIDE_LEFT_SOLE


def test_t6_mirror_rbs_to_rs():
    m = machine_at(SupportState.RBS, C_R + [0.0, 0.01])
    lift = twist(left_foot_vz=FULL)
    out = m.step(inputs(lift, fz_l=UNLOADED, zmp=C_R), DT)
    assert out.state == SupportState.RBS
    assert out.reason == SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_RIGHT_CENTRE
    assert out.r_ref[1] < C_R[1] + 0.01  # moving toward the right sole
    for _ in range(200):
        out = m.step(inputs(lift, fz_l=80.0, zmp=C_R), DT)
    assert out.state == SupportState.RBS
    assert out.reason == SupervisorReason.LIFT_WAITS_LEFT_FOOT_LOADED
    assert out.detail == "lift waits: left foot still loaded (fz_l=80 N >= 50 N)"
    out = m.step(inputs(lift, fz_l=UNLOADED, zmp=[0.0125, -0.095 + 0.075]), DT)
    assert out.reason == SupervisorReason.LIFT_WAITS_ZMP_OUTSIDE_RIGHT_SOLE
    out = m.step(inputs(lift, fz_l=UNLOADED, zmp=C_R), DT)
    assert out.state == SupportState.RS
    assert not out.left_is_support and out.right_is_support
    np.testing.assert_array_equal(foot(out, "left"), lift[30:36])
    assert np.all(foot(out, "right") == 0.0)


@pytest.mark.parametrize("state, command, reason", [
    (SupportState.LBS, dict(left_foot_vz=FULL), SupervisorReason.LEFT_LIFT_REFUSED_LEFT_IS_SUPPORT),
    (SupportState.RBS, dict(right_foot_vz=FULL),
     SupervisorReason.RIGHT_LIFT_REFUSED_RIGHT_IS_SUPPORT),
])
def test_boundary_support_foot_lift_only_shifts_r_ref(state, command, reason):
    m = machine_at(state, MIDDLE)
    toward = C_R if state == SupportState.LBS else C_L  # lifting shifts toward the other foot
    out = m.step(inputs(twist(**command), fz_l=UNLOADED, fz_r=UNLOADED, zmp=MIDDLE), DT)
    assert out.state == state and out.reason == reason
    assert_feet_zero(out)
    np.testing.assert_allclose(out.r_ref[:2], MIDDLE + STEP_FULL * (toward - MIDDLE) / (LENGTH / 2))


def test_boundary_support_refuses_foot_xy_and_rotation():
    m = machine_at(SupportState.LBS, MIDDLE)
    out = m.step(inputs(twist(right_foot_vx=0.05, right_foot_vz=-FULL)), DT)
    assert out.state == SupportState.LBS
    assert out.reason == SupervisorReason.RIGHT_FOOT_MOTION_REFUSED_BOTH_SUPPORT
    assert_feet_zero(out)
    assert out.r_ref[1] < MIDDLE[1]  # the z part still shifts r_ref (T9)


# --- LS / RS: transitions 4, 5, 7, 8 ---------------------------------------------

def test_t4_free_right_foot_passes_all_components_and_left_is_refused():
    m = machine_at(SupportState.LS, C_L)
    free = twist(right_foot_wx=0.1, right_foot_wy=-0.2, right_foot_wz=0.3,
                 right_foot_vx=0.04, right_foot_vy=-0.01, right_foot_vz=0.02, head_wz=0.3)
    out = m.step(inputs(free, fz_r=UNLOADED, zmp=C_L), DT)
    assert out.state == SupportState.LS and out.reason == SupervisorReason.NONE
    np.testing.assert_array_equal(out.gated_twists, free)
    refused = free + twist(left_foot_vx=0.05)
    right_in_air = RIGHT_SOLE + [0.1, 0.0, 0.05, 0.2]
    out = m.step(inputs(refused, fz_r=UNLOADED, zmp=C_L, right_sole=right_in_air), DT)
    assert out.state == SupportState.LS
    assert out.reason == SupervisorReason.LEFT_SUPPORT_FOOT_COMMAND_REFUSED
    assert np.all(foot(out, "left") == 0.0)
    np.testing.assert_array_equal(foot(out, "right"), free[24:30])
    np.testing.assert_allclose(out.r_ref, [*C_L, COM_HEIGHT])  # free foot's motion ignored
    out = m.step(inputs(twist(left_foot_vz=-FULL), fz_r=UNLOADED, zmp=C_L), DT)
    assert out.reason == SupervisorReason.LEFT_SUPPORT_FOOT_COMMAND_REFUSED
    np.testing.assert_allclose(out.r_ref[:2], C_L)  # a support-foot z does not shift r_ref


def test_t5_touchdown_only_at_threshold():
    m = machine_at(SupportState.LS, C_L)
    down = twist(right_foot_vz=-0.01)
    out = m.step(inputs(down, fz_r=49.0, zmp=C_L), DT)
    assert out.state == SupportState.LS
    # on the ground, the free foot comes down at the landing speed
    np.testing.assert_array_equal(foot(out, "right"), twist(right_foot_vz=-PARAMS.landing_speed)[24:30])
    out = m.step(inputs(twist(right_foot_vx=0.01), fz_r=60.0, zmp=C_L), DT)
    assert out.state == SupportState.LS  # loaded but not commanded down
    out = m.step(inputs(down, fz_r=50.0, zmp=C_L), DT)
    assert out.state == SupportState.LBS
    assert out.left_is_support and out.right_is_support
    assert_feet_zero(out)
    np.testing.assert_allclose(out.r_ref[:2], C_L)  # no jump at touchdown


def test_t7_t8_mirror_rs():
    m = machine_at(SupportState.RS, C_R)
    free = twist(left_foot_vx=0.03, left_foot_wz=-0.1)
    out = m.step(inputs(free + twist(right_foot_vy=0.02), fz_l=UNLOADED, zmp=C_R), DT)
    assert out.state == SupportState.RS
    assert out.reason == SupervisorReason.RIGHT_SUPPORT_FOOT_COMMAND_REFUSED
    np.testing.assert_array_equal(out.gated_twists, free)
    out = m.step(inputs(twist(left_foot_vz=-0.01), fz_l=49.0, zmp=C_R), DT)
    assert out.state == SupportState.RS
    out = m.step(inputs(twist(left_foot_vz=-0.01), fz_l=50.0, zmp=C_R), DT)
    assert out.state == SupportState.RBS
    assert_feet_zero(out)


# --- return to CS (T10) ---------------------------------------------------------

@pytest.mark.parametrize("state, start", [(SupportState.LBS, C_L), (SupportState.RBS, C_R)])
def test_t10_from_boundary_support_is_immediate_and_smooth(state, start):
    m = machine_at(state, start)
    previous = m.r_ref
    out = m.step(inputs(return_to_cs=True), DT)
    assert out.state == SupportState.CS and out.reason == SupervisorReason.NONE
    steps = [np.linalg.norm(out.r_ref - previous)]
    previous = out.r_ref
    for k in range(1000):
        # The request is a button press: released after 0.1 s, r_ref keeps going.
        out = m.step(inputs(return_to_cs=k < 20), DT)
        assert out.state == SupportState.CS
        steps.append(np.linalg.norm(out.r_ref - previous))
        previous = out.r_ref
    assert max(steps) <= STEP_FULL + 1e-12
    assert steps[0] == pytest.approx(STEP_FULL)
    np.testing.assert_allclose(out.r_ref, [*MIDDLE, COM_HEIGHT], atol=1e-12)


def test_t10_ignores_foot_commands_while_requested():
    m = machine_at(SupportState.LBS, C_L)
    out = m.step(inputs(twist(right_foot_vz=FULL), return_to_cs=True), DT)
    assert out.state == SupportState.CS
    assert out.reason == SupervisorReason.FOOT_COMMANDS_IGNORED_RETURNING_TO_CS
    assert out.r_ref[1] < C_L[1]  # toward the middle, not back to the left
    assert_feet_zero(out)
    out = m.step(inputs(return_to_cs=True), DT)
    assert out.state == SupportState.CS and out.reason == SupervisorReason.NONE


@pytest.mark.parametrize("state, reason, free", [
    (SupportState.LS, SupervisorReason.RETURN_TO_CS_REFUSED_RIGHT_FREE, "right"),
    (SupportState.RS, SupervisorReason.RETURN_TO_CS_REFUSED_LEFT_FREE, "left"),
])
def test_t10_refused_while_a_foot_is_free(state, reason, free):
    m = machine_at(state, C_L if state == SupportState.LS else C_R)
    support_centre = m.r_ref
    move = twist(**{f"{free}_foot_vx": 0.02})
    kw = {"fz_r" if free == "right" else "fz_l": UNLOADED}
    out = m.step(inputs(move, return_to_cs=True, **kw), DT)
    assert out.state == state and out.reason == reason
    assert out.detail == f"return to CS refused: {free} foot is free; put it down first"
    k = FOOT_SIDE[free]
    np.testing.assert_array_equal(foot(out, free), move[6 * k:6 * k + 6])
    np.testing.assert_allclose(out.r_ref, support_centre)
    # After touchdown the request is accepted.
    down = twist(**{f"{free}_foot_vz": -0.01})
    kw = {"fz_r" if free == "right" else "fz_l": LOADED}
    out = m.step(inputs(down, return_to_cs=True, **kw), DT)
    assert out.state in (SupportState.LBS, SupportState.RBS)
    out = m.step(inputs(return_to_cs=True), DT)
    assert out.state == SupportState.CS


# --- invariants under random command sequences ---------------------------------

FIG4_EDGES = {
    (SupportState.CS, SupportState.LBS), (SupportState.CS, SupportState.RBS),    # T1, T2
    (SupportState.LBS, SupportState.LS), (SupportState.RBS, SupportState.RS),    # T3, T6
    (SupportState.LS, SupportState.LBS), (SupportState.RS, SupportState.RBS),    # T5, T8
    (SupportState.LBS, SupportState.CS), (SupportState.RBS, SupportState.CS),    # T10
}
WEIGHT = 570.0  # N, robot weight for quasi-static foot loads


def test_random_sequences_keep_invariants():
    rng = np.random.default_rng(20040426)
    # A fast r_ref so that short random segments reach both sole centres.
    params = SupervisorParams(com_shift_speed=0.3)
    step_full = params.com_shift_speed * DT
    m = FootStateMachine(params, [*MIDDLE, COM_HEIGHT])
    left_sole, right_sole = LEFT_SOLE.copy(), RIGHT_SOLE.copy()
    transitions = collections.Counter()
    previous_state = m.state
    for _ in range(800):  # segments of piecewise-constant commands
        command = np.zeros(NUM_TWISTS)
        for _ in range(rng.integers(1, 3)):  # one or two joysticks
            target = rng.choice([0, 1, 2, 3, 4, 5, 4, 5, 4, 5])
            axis = rng.choice([0, 1, 2, 3, 4, 5, 5, 5])
            command[6 * target + axis] = rng.uniform(-1.5, 1.5) * FULL
        return_to_cs = rng.random() < 0.05
        # Measurements: quasi-static (ZMP under r_ref, load shared by s) or arbitrary.
        quasi_static = rng.random() < 0.5
        fz_pick = rng.choice([0.0, 30.0, 49.9, 50.0, 290.0], 2)
        zmp_pick = rng.choice([0.0, 0.5, 1.0, 2.0])
        wander = rng.uniform(-1.0, 1.0, 4) * [2e-4, 2e-4, 0.0, 1e-3]  # free foot, per tick
        for _ in range(rng.integers(1, 80)):
            c_l, c_r = sole_centre(left_sole, "left"), sole_centre(right_sole, "right")
            if quasi_static and m.machine.initialised:
                zmp = m.r_ref[:2]
                fz_l = 0.0 if m.state == SupportState.RS else WEIGHT * (1.0 - m.s)
                fz_r = 0.0 if m.state == SupportState.LS else WEIGHT * m.s
            else:
                zmp = c_l + zmp_pick * (c_r - c_l) if zmp_pick <= 1.0 else c_l + [0.12, 0.0]
                fz_l, fz_r = fz_pick
            soles_still = m.state not in (SupportState.LS, SupportState.RS)
            if m.state == SupportState.LS:  # the free foot wanders in the air
                right_sole = right_sole + wander
            elif m.state == SupportState.RS:
                left_sole = left_sole + wander
            before = m.r_ref
            out = m.step(inputs(command, return_to_cs=return_to_cs, fz_l=fz_l, fz_r=fz_r,
                                zmp=zmp, left_sole=left_sole, right_sole=right_sole), DT)
            transitions[previous_state, out.state] += 1
            c_l, c_r = sole_centre(left_sole, "left"), sole_centre(right_sole, "right")
            # r_ref on the segment between the measured sole centres, z held.
            assert 0.0 <= m.s <= 1.0
            np.testing.assert_allclose(out.r_ref[:2], c_l + m.s * (c_r - c_l), atol=1e-12)
            assert out.r_ref[2] == COM_HEIGHT
            # Never both feet free; support feet never move.
            assert out.left_is_support or out.right_is_support
            if out.left_is_support:
                assert np.all(foot(out, "left") == 0.0)
            if out.right_is_support:
                assert np.all(foot(out, "right") == 0.0)
            # Head, hands and torso untouched.
            np.testing.assert_array_equal(out.gated_twists[:24], command[:24])
            # A loaded foot is never released.
            if previous_state != out.state and out.state == SupportState.LS:
                assert fz_r < params.force_threshold
            if previous_state != out.state and out.state == SupportState.RS:
                assert fz_l < params.force_threshold
            # While the soles stand still r_ref moves at most com_shift_speed.
            if soles_still:
                assert np.linalg.norm(out.r_ref - before) <= step_full + 1e-9
            assert out.detail.startswith(REASON_TEXT[out.reason])
            previous_state = out.state
    # Only the edges of Fig. 4, and (not vacuous) each of them several times.
    taken = {edge for edge in transitions if edge[0] != edge[1]}
    assert taken <= FIG4_EDGES
    for edge in FIG4_EDGES:
        assert transitions[edge] >= 3, (edge, transitions)


# --- landing -------------------------------------------------------------------

@pytest.mark.parametrize("state, free, other_sole", [
    (SupportState.LS, "right", RIGHT_SOLE), (SupportState.RS, "left", LEFT_SOLE)])
def test_a_free_foot_near_the_ground_comes_down_at_the_landing_speed(state, free, other_sole):
    m = machine_at(state, C_L if state == SupportState.LS else C_R)
    unloaded = {"fz_r": UNLOADED} if free == "right" else {"fz_l": UNLOADED}
    sole_key = f"{free}_sole"
    down = twist(**{f"{free}_foot_vz": -FULL, f"{free}_foot_vx": 0.02})

    def at_height(h, command=down):
        sole = other_sole + [0.0, 0.0, h, 0.0]
        return m.step(inputs(command, zmp=C_L if free == "right" else C_R, **unloaded, **{sole_key: sole}), DT)

    high = at_height(PARAMS.landing_height + 0.001)            # above the landing band: as commanded
    np.testing.assert_array_equal(foot(high, free), down[6 * FOOT_SIDE[free]:6 * FOOT_SIDE[free] + 6])
    assert high.reason == SupervisorReason.NONE
    low = at_height(0.5 * PARAMS.landing_height)               # in it: vz limited, the rest passes
    expected = down[6 * FOOT_SIDE[free]:6 * FOOT_SIDE[free] + 6].copy()
    expected[5] = -PARAMS.landing_speed
    np.testing.assert_array_equal(foot(low, free), expected)
    assert low.state == state and low.reason == SupervisorReason.FREE_FOOT_LANDING
    assert "mm/s" in low.detail and low.detail.startswith(REASON_TEXT[low.reason])
    slow = twist(**{f"{free}_foot_vz": -0.5 * PARAMS.landing_speed})
    out = at_height(0.0, slow)                                 # slower than the limit: untouched
    assert foot(out, free)[5] == pytest.approx(-0.5 * PARAMS.landing_speed)
    assert out.reason == SupervisorReason.NONE
    up = twist(**{f"{free}_foot_vz": FULL})
    assert foot(at_height(0.0, up), free)[5] == FULL            # a lift is never limited


def test_landing_height_zero_switches_the_limit_off():
    params = SupervisorParams(landing_height=0.0)
    m = FootStateMachine(params, [*C_L, COM_HEIGHT], SupportState.LS)
    m.step(inputs(fz_r=UNLOADED, zmp=C_L), DT)
    out = m.step(inputs(twist(right_foot_vz=-FULL), fz_r=UNLOADED, zmp=C_L), DT)
    assert foot(out, "right")[5] == -FULL
    assert out.reason == SupervisorReason.NONE


def test_landing_does_not_apply_to_support_feet():
    m = machine_at(SupportState.LBS, C_L)
    out = m.step(inputs(twist(right_foot_vz=-FULL), zmp=C_L), DT)
    assert out.state == SupportState.LBS
    assert_feet_zero(out)
    assert out.reason == SupervisorReason.NONE


# --- foot clearance ----------------------------------------------------------------

def test_sole_gap_distance_and_direction():
    gap, away = sole_gap(RIGHT_SOLE, "right", LEFT_SOLE, "left")
    assert gap == pytest.approx(0.03)                  # inner edges at -0.015 and +0.015 m
    np.testing.assert_allclose(away, [0.0, -1.0], atol=1e-12)
    ahead = [0.3, 0.0, 0.0, 0.0]                       # toe-to-heel 0.19 - 0.135 m
    gap, away = sole_gap(ahead, "right", LEFT_SOLE, "left")
    assert gap == pytest.approx(0.055)
    np.testing.assert_allclose(away, [1.0, 0.0], atol=1e-12)
    corner = [0.3, -0.2, 0.0, 0.0]                     # nearest: the free sole's heel-inner corner
    gap, away = sole_gap(corner, "right", LEFT_SOLE, "left")
    d = np.array([0.19 - 0.135, -0.2 + 0.08 - (0.095 - 0.08)])
    assert gap == pytest.approx(np.linalg.norm(d))
    np.testing.assert_allclose(away, d / np.linalg.norm(d))
    overlap = [0.0, 0.05, 0.0, 0.0]
    gap, away = sole_gap(overlap, "right", LEFT_SOLE, "left")
    assert gap < 0.0
    np.testing.assert_allclose(away, [0.0, -1.0], atol=1e-12)
    # yaw counts: the left sole turned by -90 deg about its origin points its toe to -y,
    # 0.135 m from its origin at y = 0.095: 0.04 m past the right sole's inner edge
    turned = LEFT_SOLE + [0.0, 0.0, 0.0, -math.pi / 2]
    gap, _ = sole_gap(RIGHT_SOLE, "right", turned, "left")
    assert gap < 0.0
    turned_away = LEFT_SOLE + [0.0, 0.0, 0.0, math.pi / 2]   # toe to +y, heel 0.11 m toward -y
    gap, _ = sole_gap(RIGHT_SOLE + [0.0, -0.1, 0.0, 0.0], "right", turned_away, "left")
    assert gap == pytest.approx((0.095 - 0.11) - (-0.195 + 0.08))


@pytest.mark.parametrize("state, free, support_sole, free_sole", [
    (SupportState.LS, "right", LEFT_SOLE, RIGHT_SOLE), (SupportState.RS, "left", RIGHT_SOLE, LEFT_SOLE)])
def test_a_free_foot_is_held_off_the_support_foot(state, free, support_sole, free_sole):
    params = PARAMS
    m = machine_at(state, C_L if state == SupportState.LS else C_R)
    inward = 1.0 if free == "right" else -1.0        # +y moves the right foot toward the left one
    unloaded = {"fz_r": UNLOADED} if free == "right" else {"fz_l": UNLOADED}
    lifted = [0.0, 0.0, 0.03, 0.0]

    def at(offset_y, command):
        sole = free_sole + lifted + [0.0, offset_y, 0.0, 0.0]
        return m.step(inputs(command, zmp=C_L if free == "right" else C_R, **unloaded,
                             **{f"{free}_sole": sole}), DT)

    k = 6 * FOOT_SIDE[free]
    toward = twist(**{f"{free}_foot_vy": inward * FULL, f"{free}_foot_vx": 0.02})
    far = at(0.0, toward)                                  # 30 mm gap: passes
    np.testing.assert_array_equal(foot(far, free), toward[k:k + 6])
    near = at(inward * (0.03 - 0.5 * params.foot_clearance), toward)   # 5 mm gap
    assert foot(near, free)[4] == pytest.approx(0.0, abs=1e-12)        # the closing motion is refused
    assert foot(near, free)[3] == pytest.approx(0.02)                  # the motion along it passes
    assert near.reason == SupervisorReason.FREE_FOOT_CLEARANCE
    assert "gap 5.0 mm" in near.detail
    away = twist(**{f"{free}_foot_vy": -inward * FULL})
    np.testing.assert_array_equal(foot(at(inward * 0.029, away), free), away[k:k + 6])


def test_foot_clearance_zero_passes_a_closing_command():
    params = SupervisorParams(foot_clearance=0.0)
    m = FootStateMachine(params, [*C_L, COM_HEIGHT], SupportState.LS)
    m.step(inputs(fz_r=UNLOADED, zmp=C_L), DT)
    toward = twist(right_foot_vy=FULL)
    out = m.step(inputs(toward, fz_r=UNLOADED, zmp=C_L, right_sole=RIGHT_SOLE + [0, 0.025, 0.03, 0]), DT)
    assert foot(out, "right")[4] == FULL                  # 5 mm gap, no clearance asked


def test_a_capture_step_holds_the_machine():
    """While the stabilizer's capture step moves the feet, the machine keeps its state and
    r_ref, passes no foot command (other targets pass) and says why; afterwards it goes on."""
    m = machine_at(SupportState.LS, C_L)
    r_ref = m.machine.r_ref.copy()
    cmd = twist(right_foot_vx=FULL, right_foot_vz=-FULL, torso_vx=0.02)
    held = dataclasses.replace(inputs(cmd, fz_r=400.0), capture_step=True)
    for _ in range(10):
        out = m.step(held, DT)
        assert out.state == SupportState.LS, "no touchdown transition while the reflex steps"
        assert out.reason == SupervisorReason.CAPTURE_STEP and "capture step" in out.detail
        assert_feet_zero(out)
        assert out.gated_twists[6 * TARGETS.index("torso") + 3] == 0.02
    np.testing.assert_array_equal(m.machine.r_ref, r_ref)
    out = m.step(inputs(cmd, fz_r=400.0), DT)
    assert out.state == SupportState.LBS, "the operator's down command lands the loaded foot (T5)"


def test_the_com_shift_is_held_while_the_rmc_reports_its_momentum_term_at_a_joint_limit():
    """LBS, the right foot lifted: r_ref moves toward the left sole; with com_shift_held it
    stays where it is and the reason names the limit; the flag gone, it moves on."""
    machine = FootStateMachine(SupervisorParams(), np.array([0.0125, 0.0, 0.78]), SupportState.LBS)
    twists = np.zeros(36)
    twists[6 * 4 + 5] = 0.05
    soles = dict(left_sole=np.array([0.0, 0.095, 0.0, 0.0]), right_sole=np.array([0.0, -0.095, 0.0, 0.0]))
    inputs = dict(twists=twists, return_to_cs=False, fz_l=400.0, fz_r=170.0, zmp=np.array([0.01, 0.03]), **soles)
    machine.step(SupervisorInputs(**inputs))
    s = machine.s
    out = machine.step(SupervisorInputs(**inputs, com_shift_held=True))
    assert machine.s == s and out.reason == SupervisorReason.COM_SHIFT_HELD_JOINT_LIMIT
    machine.step(SupervisorInputs(**inputs))
    assert machine.s < s
