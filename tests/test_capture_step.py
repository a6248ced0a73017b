"""The capture step's math (systems/stepping/capture_step.py), without a diagram."""
import dataclasses
import math

import numpy as np
import pytest

from systems.stepping import capture_step as cs
from systems.stepping.capture_step import (IDLE, LANDED, SWING, CaptureStepState, capture_point, choose_swing_side,
                                  landed_correction, landing_point, nearest_point_in_polygon,
                                  rotation_matrix, rotation_vector, swing_position, through_measured_waist)
from systems.humanoid_model import SOLE_X, SOLE_Y, sole_center
from models.robot_description import HUMANOID
from systems.balance.leg_ik import rot_x, rot_y, rot_z
from systems.balance.stabilizer_laws import StabilizerGains, StabilizerInputs
from systems.stepping.step_config import MAX_CROUCH_SHARE, CaptureStepConfig
from systems.zmp import convex_hull, distance_inside_polygon, sole_centre, sole_polygon

G = 9.81
SOLE_LENGTH = SOLE_X[1] - SOLE_X[0]


def soles(left=(0.0, 0.095), right=(0.0, -0.095)):
    p = {"left": np.array([*left, 0.0]), "right": np.array([*right, 0.0])}
    return p, {"left": np.eye(3), "right": np.eye(3)}


def centre(side, p_WS):
    return p_WS[side][:2] + sole_center(side)


def inputs(support, fz=(300.0, 300.0), **kw):
    p_WS, R_WS = soles(**kw)
    return StabilizerInputs(
        zmp_ref=np.zeros(2), waist_rpy_ref=np.zeros(3), support=support,
        wrench={"left": np.r_[0, 0, 0, 0, 0, fz[0]], "right": np.r_[0, 0, 0, 0, 0, fz[1]]},
        zmp=np.zeros(2), waist_rpy=np.zeros(3), waist_rate=np.zeros(3), R_WS=R_WS, p_WS=p_WS)


def test_capture_point_of_the_linear_inverted_pendulum():
    xi, omega = capture_point(np.array([0.01, 0.02, 0.8]), np.zeros(3))
    assert omega == pytest.approx(math.sqrt(G / 0.8))
    np.testing.assert_allclose(xi, [0.01, 0.02])
    xi, omega = capture_point(np.array([0.0, 0.0, 0.8]), np.array([0.5, -0.2, 0.3]))
    np.testing.assert_allclose(xi, np.array([0.5, -0.2]) / math.sqrt(G / 0.8))


def test_nearest_point_in_polygon():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    np.testing.assert_allclose(nearest_point_in_polygon([0.3, 0.4], square), [0.3, 0.4])
    np.testing.assert_allclose(nearest_point_in_polygon([1.5, 0.4], square), [1.0, 0.4])
    np.testing.assert_allclose(nearest_point_in_polygon([-1.0, 2.0], square), [0.0, 1.0])


def test_the_swing_foot_is_the_free_one_or_the_one_the_robot_falls_toward():
    p_WS, R_WS = soles()
    fz = {"left": 100.0, "right": 400.0}
    assert choose_swing_side(np.array([0.3, 0.0]), {"left": True, "right": False}, p_WS, R_WS, fz) == "right"
    assert choose_swing_side(np.array([0.3, 0.0]), {"left": False, "right": True}, p_WS, R_WS, fz) == "left"
    both = {"left": True, "right": True}
    # forward: the less loaded foot
    assert choose_swing_side(np.array([0.3, 0.0]), both, p_WS, R_WS, fz) == "left"
    assert choose_swing_side(np.array([0.3, 0.0]), both, p_WS, R_WS, {"left": 400.0, "right": 100.0}) == "right"
    # sideways beyond a sole centre: that foot steps out, whatever the loads
    assert choose_swing_side(np.array([0.0, 0.3]), both, p_WS, R_WS, fz) == "left"
    assert choose_swing_side(np.array([0.0, -0.3]), both, p_WS, R_WS, {"left": 400.0, "right": 100.0}) == "right"


def test_landing_point_is_the_predicted_capture_point():
    """xi_T = p + (xi - p) e^(omega T) with p the stance sole's nearest point, plus the overshoot."""
    p_WS, R_WS = soles()
    omega, T = math.sqrt(G / 0.76), 0.3
    c_left = centre("left", p_WS)
    xi = np.array([0.2, c_left[1]])     # straight ahead of the left sole centre
    got = landing_point(xi, omega, "right", "left", p_WS, R_WS, step_time=T, overshoot=0.02,
                        max_length=1.0, min_width=0.16)
    p = np.array([SOLE_X[1], c_left[1]])
    expected_x = p[0] + (xi[0] - p[0]) * math.exp(omega * T) + 0.02
    np.testing.assert_allclose(got, [expected_x, c_left[1]], atol=1e-9)   # in line: a tandem step


def test_landing_point_keeps_clear_of_the_stance_sole_and_never_crosses():
    p_WS, R_WS = soles()
    kw = dict(step_time=0.3, overshoot=0.0, max_length=0.4, min_width=0.16)
    c_left = centre("left", p_WS)
    omega = 3.6
    # a short step ahead is put clear of the stance sole, in line at most
    got = landing_point(c_left + [0.14, 0.0], omega, "right", "left", p_WS, R_WS, step_time=0.0,
                        overshoot=0.0, max_length=0.4, min_width=0.16)
    assert got[0] - c_left[0] >= SOLE_LENGTH + 0.02 - 1e-9
    assert got[1] <= c_left[1] + 1e-9
    # ahead and toward the stance side: stops in line (the right foot does not cross the left)
    got = landing_point(c_left + [0.2, 0.1], omega, "right", "left", p_WS, R_WS, **kw)
    assert got[1] == pytest.approx(c_left[1])
    # beside the stance sole: the width is kept
    got = landing_point(c_left + [0.02, -0.05], omega, "right", "left", p_WS, R_WS, **kw)
    assert c_left[1] - got[1] == pytest.approx(0.16)
    # far: limited to step.max_length from the stance centre
    got = landing_point(c_left + [0.0, -2.0], omega, "right", "left", p_WS, R_WS, **kw)
    assert np.hypot(*(got - c_left)) == pytest.approx(0.4)


def test_a_step_ahead_from_double_support_keeps_its_own_track():
    """Ahead of the stance sole, ``width_ahead`` keeps the landing sole that far to its
    own side (a step from double support goes forward in the foot's track, not onto the
    capture point between the feet); a wider target is kept, and without it the step is
    a tandem one."""
    p_WS, R_WS = soles()
    kw = dict(step_time=0.3, overshoot=0.0, max_length=0.45, min_width=0.16)
    c_left = centre("left", p_WS)
    xi = c_left + [0.16, -0.05]                   # ahead of the toes, toward the right foot
    tandem = landing_point(xi, 3.6, "right", "left", p_WS, R_WS, **kw)
    tracked = landing_point(xi, 3.6, "right", "left", p_WS, R_WS, width_ahead=0.16, **kw)
    assert tracked[0] == pytest.approx(tandem[0]) and tracked[0] - c_left[0] >= SOLE_LENGTH + 0.02 - 1e-9
    assert c_left[1] - tandem[1] < 0.16
    assert c_left[1] - tracked[1] == pytest.approx(0.16)
    wide = landing_point(c_left + [0.1, -0.3], 3.6, "right", "left", p_WS, R_WS, width_ahead=0.16, **kw)
    assert c_left[1] - wide[1] > 0.16


def test_update_widens_only_a_step_from_double_support():
    """The same forward capture point: stepping from double support the right foot lands
    in its own track (``step.min_width_ahead``), from single support (the left foot alone)
    in line with the LIP's target."""
    g = StabilizerGains()
    com, v = np.array([0.02, 0.0, 0.76]), np.array([1.0, 0.0, 0.0])
    double = cs.update(g, CaptureStepState(), inputs({"left": True, "right": True}, fz=(400.0, 200.0)),
                       com, v, 0.005)
    single = cs.update(g, CaptureStepState(), inputs({"left": True, "right": False}, fz=(600.0, 0.0)),
                       com, v, 0.005)
    assert double.phase == single.phase == SWING and double.swing_side == single.swing_side == "right"
    assert double.double == 1 and single.double == 0
    p_WS, _ = soles()
    c_left = centre("left", p_WS)
    width = {k: c_left[1] - (st.p_land[1] + sole_center("right")[1]) for k, st in (("d", double), ("s", single))}
    assert width["d"] == pytest.approx(g.step.min_width_ahead)
    assert width["s"] < 0.1


def test_swing_starts_and_ends_where_it_should_and_comes_down_vertically():
    state = CaptureStepState(phase=SWING, p_start=np.array([0.0, -0.095, 0.03]),
                             p_land=np.array([0.35, 0.08, -0.005]))
    T, h = 0.3, 0.04
    state.t = 0.0
    np.testing.assert_allclose(swing_position(state, T, h), state.p_start)
    state.t = T
    np.testing.assert_allclose(swing_position(state, T, h), state.p_land, atol=1e-12)
    state.t = cs.HORIZONTAL_FRACTION * T
    late = swing_position(state, T, h)
    np.testing.assert_allclose(late[:2], state.p_land[:2])
    assert late[2] > state.p_land[2] + 0.01, "above the ground when the foot is over its landing point"
    state.t = 0.5 * T
    assert swing_position(state, T, h)[2] == pytest.approx(0.5 * (0.03 - 0.005) + h)


def test_within_reach_pulls_the_ankle_onto_the_sphere_around_the_hip():
    hip = np.array([0.1, -0.1, 0.6])
    near = np.array([0.2, -0.1, 0.2])
    np.testing.assert_array_equal(cs.within_reach(hip, near, 0.582), near)
    far = np.array([0.5, -0.1, 0.1])
    out = cs.within_reach(hip, far, 0.582)
    assert np.linalg.norm(out - hip) == pytest.approx(0.582)
    # along the line from the hip: the same direction, so the foot is raised, not dragged
    np.testing.assert_allclose((out - hip) / np.linalg.norm(out - hip), (far - hip) / np.linalg.norm(far - hip))


def test_a_target_beyond_reach_is_held_at_the_top_of_the_swing_not_raised_toward_the_hip():
    """Along the line to the hip the far target would come up to z 0.19 m; with the swing's
    top at 0.12 m it stays there, on the reach sphere, in the vertical plane through the hip
    and the target (pulled in horizontally only)."""
    hip = np.array([0.1, -0.1, 0.6])
    far = np.array([0.6, 0.1, 0.1])
    along = cs.within_reach(hip, far, 0.582)
    assert along[2] > 0.15
    held = cs.within_reach(hip, far, 0.582, z_max=0.12)
    assert held[2] == pytest.approx(0.12)
    assert np.linalg.norm(held - hip) == pytest.approx(0.582)
    d, h = far[:2] - hip[:2], held[:2] - hip[:2]
    assert d[0] * h[1] - d[1] * h[0] == pytest.approx(0.0, abs=1e-12) and d @ h > 0
    # below the top, or within reach, nothing changes
    np.testing.assert_array_equal(cs.within_reach(hip, far, 0.582, z_max=0.3), along)
    near = np.array([0.2, -0.1, 0.2])
    np.testing.assert_array_equal(cs.within_reach(hip, near, 0.582, z_max=0.0), near)


def test_the_top_of_a_swing_is_its_higher_end_plus_its_apex():
    state = CaptureStepState(phase=SWING, p_start=np.array([0.0, 0.0, 0.03]), p_land=np.array([0.3, 0.0, -0.005]))
    assert cs.swing_top(state, 0.02) == pytest.approx(0.05)


def test_the_waist_comes_down_over_the_swing_and_is_down_at_its_end():
    T, crouch = 0.3, 0.05
    depth = [cs.swing_crouch(CaptureStepState(phase=SWING, t=t), T, crouch) for t in np.linspace(0.0, 0.4, 41)]
    assert depth[0] == 0.0 and depth[15] == pytest.approx(0.5 * crouch) and depth[30] == pytest.approx(crouch)
    assert depth[-1] == pytest.approx(crouch), "held at the end"
    assert np.all(np.diff(depth) >= 0.0)


@pytest.mark.parametrize("crouch, T", [(0.06, 0.2), (0.08, 0.25), (0.03, 0.15)])
def test_a_bounded_crouch_never_accelerates_the_waist_down_faster_than_its_bound(crouch, T):
    """Where the quintic's peak (5.77 crouch / T^2) is above the bound, the planned crouch
    accelerates down at most ``max_accel``, brakes harder, and is down and at rest at the
    swing's end; its speed never exceeds :func:`crouch_peak_speed`."""
    max_accel = 0.6 * cs.GRAVITY
    assert cs.QUINTIC_PEAK_ACCELERATION * crouch / T ** 2 > max_accel
    dt = T / 2000
    t = np.arange(0.0, T + 1e-12, dt)
    depth = np.array([cs.swing_crouch(CaptureStepState(phase=SWING, t=x), T, crouch, max_accel) for x in t])
    speed = np.diff(depth) / dt
    accel = np.diff(speed) / dt
    assert depth[0] == 0.0 and depth[-1] == pytest.approx(crouch) and np.all(np.diff(depth) >= 0.0)
    assert accel.max() <= max_accel * (1 + 1e-3), "down no faster than the bound"
    assert accel.min() < -max_accel, "it brakes harder than it accelerated"
    assert speed.max() <= cs.crouch_peak_speed(crouch, T, max_accel) * (1 + 1e-6)
    assert speed[-1] == pytest.approx(0.0, abs=1e-3 * speed.max()), "at rest at the end"
    assert np.abs(np.diff(speed)).max() < 0.01 * speed.max(), "its speed has no jump"
    peak = cs.bounded_crouch_peak(crouch, T, max_accel)
    share = cs.bounded_crouch_share(peak)
    assert 0.5 < share <= MAX_CROUCH_SHARE
    assert cs.bounded_crouch(share, peak) == pytest.approx(share), "its speed symmetric about each half's middle"
    assert np.max(np.diff(accel[1:-1]) / dt) <= cs.QUINTIC_START_JERK * crouch / T ** 3 * 1.01, \
        "its jerk no more than the quintic's at its start"


def test_a_crouch_within_its_bound_is_the_quintic():
    """A crossover's 0.35 s swing lowers 6 cm at 0.29 g at most: the quintic, as with no bound."""
    for t in np.linspace(0.0, 0.35, 15):
        state = CaptureStepState(phase=SWING, t=t)
        assert cs.swing_crouch(state, 0.35, 0.06, 0.6 * cs.GRAVITY) == cs.swing_crouch(state, 0.35, 0.06)
    assert cs.bounded_crouch_peak(0.06, 0.35, 0.6 * cs.GRAVITY) is None
    assert cs.crouch_peak_speed(0.06, 0.35, 0.6 * cs.GRAVITY) == pytest.approx(cs.QUINTIC_PEAK_SPEED * 0.06 / 0.35)
    assert cs.bounded_crouch_peak(0.06, 0.2, 0.6 * cs.GRAVITY) == pytest.approx(0.6 * cs.GRAVITY * 0.04 / 0.06)


def test_through_the_measured_waist_puts_the_sole_on_its_world_target():
    p_cmd, R_cmd = np.array([0.0, 0.0, 0.73]), np.eye(3)
    p_meas, R_meas = np.array([0.1, 0.01, 0.72]), rot_y(0.2) @ rot_x(-0.05)
    p_target, R_target = np.array([0.35, -0.09, 0.0]), np.eye(3)
    p_sole, R_sole = through_measured_waist(p_cmd, R_cmd, p_meas, R_meas, p_target, R_target)
    # tracked legs hold the sole where the command has it relative to the waist
    p_world = p_meas + R_meas @ (R_cmd.T @ (p_sole - p_cmd))
    R_world = R_meas @ R_cmd.T @ R_sole
    np.testing.assert_allclose(p_world, p_target, atol=1e-12)
    np.testing.assert_allclose(R_world, R_target, atol=1e-12)
    same = through_measured_waist(p_cmd, R_cmd, p_cmd, R_cmd, p_target, R_target)
    np.testing.assert_allclose(same[0], p_target)


def test_rotation_vector_round_trip():
    for v in (np.zeros(3), np.array([0.0, 0.2, 0.0]), np.array([0.1, -0.3, 0.05])):
        np.testing.assert_allclose(rotation_vector(rotation_matrix(v)), v, atol=1e-12)
    np.testing.assert_allclose(rotation_matrix(np.array([0.0, 0.2, 0.0])), rot_y(0.2), atol=1e-12)


def test_landed_correction_starts_continuous_then_stops_the_waist_and_settles_it_in_the_middle():
    p_WS, R_WS = soles(left=(0.35, 0.08))
    p_cmd, R_cmd = np.array([0.0, 0.0, 0.73]), np.eye(3)
    p_meas, R_meas = np.array([0.2, 0.0, 0.75]), rot_y(0.2)
    offset = np.array([0.004, -0.003])
    state = CaptureStepState(phase=LANDED, t=0.0, p_waist_land=p_meas, tilt_land=rotation_vector(R_cmd @ R_meas.T),
                             com_rest=np.array([0.3, 0.02]), waist_offset=offset)
    mid = cs.soles_midpoint(p_WS, R_WS)
    np.testing.assert_allclose(mid, 0.5 * (centre("left", p_WS) + centre("right", p_WS)))
    upright, rest, settle = 0.3, 0.05, 1.0

    def correction(t):
        state.t = t
        return landed_correction(state, p_cmd, upright, rest, settle, p_WS, R_WS)

    R, p = correction(0.0)
    # X_cmd X_meas^-1: a sole where it is in W is commanded where the legs already hold it
    np.testing.assert_allclose(R, R_cmd @ R_meas.T, atol=1e-12)
    np.testing.assert_allclose(p, p_cmd - R @ p_meas, atol=1e-12)
    # the fast phase over, the waist stands above the CoM's rest point ...
    np.testing.assert_allclose(cs.to_world(correction(0.5), p_cmd)[:2],
                               state.com_rest + offset + (1.0 - cs._quintic(0.5)) * 0.0
                               + cs._quintic(0.5) * (mid - state.com_rest), atol=1e-3)
    # ... and from the end of the settling on above the middle of the soles, upright, at
    # its landing height, not moving
    for t in (settle, 2.0):
        R, p = correction(t + 20 * upright)
        np.testing.assert_allclose(R, np.eye(3), atol=1e-9)
        np.testing.assert_allclose(cs.to_world((R, p), p_cmd), [*(mid + offset), p_meas[2]], atol=1e-6)


def test_rest_point_is_the_capture_point_kept_inside_both_soles():
    p_WS, R_WS = soles(left=(0.35, 0.08))
    inside = centre("left", p_WS) + [-0.02, 0.0]
    np.testing.assert_allclose(cs.rest_point(inside, p_WS, R_WS, 0.03), inside)
    beyond = centre("left", p_WS) + [0.3, 0.0]
    rest = cs.rest_point(beyond, p_WS, R_WS, 0.03)
    hull = convex_hull(np.vstack([sole_polygon(s, p_WS[s], R_WS[s]) for s in ("left", "right")]))
    assert distance_inside_polygon(rest, hull) == pytest.approx(0.03, abs=1e-4)
    assert rest[0] < beyond[0]


def test_update_triggers_retargets_and_lands():
    g = StabilizerGains()
    inp = inputs({"left": True, "right": False}, fz=(560.0, 0.0))
    com = np.array([0.012, 0.085, 0.765])
    state = cs.update(g, CaptureStepState(), inp, com, np.array([0.1, 0.0, 0.0]), 0.005)
    assert state.phase == IDLE, "a capture point inside the sole: no step"
    state = cs.update(g, CaptureStepState(), inp, com, np.array([0.6, 0.0, 0.0]), 0.005)
    assert state.phase == SWING and state.swing_side == "right"
    np.testing.assert_allclose(state.p_start, inp.p_WS["right"])
    first = state.p_land.copy()
    assert first[0] > SOLE_LENGTH and first[2] == pytest.approx(-g.step.press)
    faster = cs.update(g, state, inp, com, np.array([0.9, 0.0, 0.0]), 0.005)
    assert faster.p_land[0] > first[0], "re-aimed while the push still acts"
    late = CaptureStepState.from_vector(faster.to_vector())
    late.t = 0.6 * g.step.swing_time
    inp.wrench["right"][5] = 100.0      # the sole touched the ground before the end of the swing
    landed = cs.update(g, late, inp, com, np.array([0.9, 0.0, 0.0]), 0.005)
    assert landed.phase == LANDED and landed.t == 0.0
    np.testing.assert_allclose(landed.p_land[:2], swing_position(late, g.step.swing_time, 0.0)[:2])
    g.step.enabled = False
    assert cs.update(g, landed, inp, com, np.zeros(3), 0.005).phase == IDLE


def test_a_capture_point_near_the_toe_edge_steps_at_once():
    """5 mm less than the early trigger's margin (3 cm) inside the toe edge: the free foot
    steps on the first tick, ahead of the support foot. 5 mm more: no step."""
    g = StabilizerGains()
    inp = inputs({"left": True, "right": False}, fz=(560.0, 0.0))
    com = np.array([0.05, 0.085, 0.765])
    omega = math.sqrt(G / com[2])
    v = lambda inside: np.array([(SOLE_X[1] - inside - com[0]) * omega, 0.0, 0.0])  # noqa: E731
    idle = CaptureStepState()
    assert cs.update(g, idle, inp, com, v(g.step.early_margin + 0.005), 0.005) is idle
    state = cs.update(g, idle, inp, com, v(g.step.early_margin - 0.005), 0.005)
    assert state.phase == SWING and state.swing_side == "right" and state.t == 0.0
    assert sole_polygon("right", state.p_land, np.eye(3))[:, 0].max() > SOLE_X[1] + cs.MIN_STEP_REACH


def test_the_early_trigger_steps_only_where_the_step_reaches_beyond_the_edge():
    """Single support, the capture point 1 cm inside the support foot's outer edge: the
    free foot cannot land beyond it without crossing over, so no step without the
    crossover (3 cm outside, the 2 cm trigger steps anyway). Double support, 1 cm inside
    the loaded left foot's outer edge: the left foot steps out, though it carries the
    weight (the robot falls toward it), and lands beyond that edge."""
    g = StabilizerGains(step=CaptureStepConfig(crossover=False))
    com = np.array([0.0, 0.085, 0.765])
    omega = math.sqrt(G / com[2])
    edge = 0.095 + SOLE_Y["left"][1]
    v = lambda y: np.array([0.0, (y - com[1]) * omega, 0.0])  # noqa: E731
    single = inputs({"left": True, "right": False}, fz=(560.0, 0.0))
    assert cs.update(g, CaptureStepState(), single, com, v(edge - 0.01), 0.005).phase == IDLE
    assert cs.update(g, CaptureStepState(), single, com, v(edge + 0.03), 0.005).phase == SWING
    double = inputs({"left": True, "right": True}, fz=(560.0, 5.0))
    state = cs.update(g, CaptureStepState(), double, com, v(edge - 0.01), 0.005)
    assert state.phase == SWING and state.swing_side == "left"
    landed_sole = sole_polygon("left", state.p_land, np.eye(3))
    assert landed_sole[:, 1].max() > edge + cs.MIN_STEP_REACH


def test_state_vector_round_trip():
    s = CaptureStepState(phase=LANDED, side=1, t=0.25, p_start=np.arange(3.0), p_land=np.arange(3.0, 6.0),
                         p_waist_land=np.arange(6.0, 9.0), tilt_land=np.arange(9.0, 12.0),
                         com_rest=np.arange(12.0, 14.0), waist_offset=np.arange(14.0, 16.0),
                         p_stance=np.arange(16.0, 19.0), yaw_land=np.arange(19.0, 21.0), reanchor_ticks=1,
                         crouch=0.03, double=1, crossover=1, ground=np.array([0.001, -0.002]),
                         settle_time=0.6, follow=2, follow_t=0.2, follow_start=np.arange(21.0, 24.0),
                         follow_land=np.arange(24.0, 27.0), follow_back=-0.01, reach=np.array([0.004, 0.0]),
                         settle_fraction=0.1)
    v = s.to_vector()
    assert v.shape == (CaptureStepState.SIZE,)
    np.testing.assert_allclose(CaptureStepState.from_vector(v).to_vector(), v)


def test_off_segment_is_the_offset_across_the_line_through_the_sole_centres():
    p_WS, R_WS = soles(left=(0.35, 0.08))
    c_l, c_r = centre("left", p_WS), centre("right", p_WS)
    on_line = c_l + 0.3 * (c_r - c_l)
    np.testing.assert_allclose(cs.off_segment(on_line, p_WS, R_WS), 0.0, atol=1e-12)
    normal = np.array([-(c_r - c_l)[1], (c_r - c_l)[0]]) / np.hypot(*(c_r - c_l))
    np.testing.assert_allclose(cs.off_segment(on_line + 0.02 * normal, p_WS, R_WS), -0.02 * normal, atol=1e-12)


def test_landed_hands_over_after_reanchor_time_then_idles_two_ticks_later():
    g = StabilizerGains()
    inp = inputs({"left": True, "right": True})
    state = CaptureStepState(phase=LANDED, side=0, t=g.step.reanchor_time - 0.004)
    com, v = np.array([0.0, 0.0, 0.76]), np.zeros(3)
    first = cs.update(g, state, inp, com, v, 0.005)
    assert first.phase == cs.REANCHOR and first.reanchor_ticks == 0, "this tick publishes the stance"
    second = cs.update(g, first, inp, com, v, 0.005)
    assert second.phase == cs.REANCHOR and second.reanchor_ticks == 1, "the others adopt it"
    assert cs.landed(first) and cs.landed(second)
    assert cs.update(g, second, inp, com, v, 0.005).phase == IDLE


def test_landed_acceleration_is_the_second_derivative_of_the_waist_path():
    p_WS, R_WS = soles(left=(0.35, 0.08))
    state = CaptureStepState(phase=LANDED, p_waist_land=np.array([0.2, 0.01, 0.75]), tilt_land=np.zeros(3),
                             com_rest=np.array([0.3, 0.02]), waist_offset=np.array([0.004, -0.003]))
    rest, settle, h = 0.28, 1.0, 1e-4

    def waist(t):
        state.t = t
        return cs.to_world(landed_correction(state, np.zeros(3), 0.3, rest, settle, p_WS, R_WS), np.zeros(3))[:2]

    for t in (0.05, 0.3, 0.7, 1.5):
        numeric = (waist(t + h) - 2.0 * waist(t) + waist(t - h)) / h ** 2
        state.t = t
        np.testing.assert_allclose(cs.landed_acceleration(state, rest, settle, p_WS, R_WS), numeric,
                                   rtol=1e-3, atol=1e-3)
    # right after touchdown the path is the pendulum's stop: its ZMP is the rest point
    state.t = 0.0
    omega2 = 1.0 / rest ** 2
    c0 = state.p_waist_land[:2] - state.waist_offset
    np.testing.assert_allclose(c0 - cs.landed_acceleration(state, rest, settle, p_WS, R_WS) / omega2,
                               state.com_rest, atol=1e-9)


def test_the_settle_point_is_the_middle_or_the_nearest_point_of_the_line_between_the_soles():
    """fraction 0.5 (every step but a follow-up): the soles' midpoint wherever the CoM
    rests; smaller, the point of the segment between the sole centres nearest the rest
    point, kept that fraction of the segment from either end."""
    p_WS, R_WS = soles(left=(-0.1, 0.2), right=(0.1, -0.1))
    c_l, c_r = centre("left", p_WS), centre("right", p_WS)
    d = c_r - c_l
    across = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    for rest in (c_l, c_l + 0.05 * across, c_r + 0.3 * d):
        np.testing.assert_allclose(cs.settle_point(rest, p_WS, R_WS, 0.5), 0.5 * (c_l + c_r), atol=1e-12)
    # beside the left sole centre, off the line: its foot on the line (30 % along)
    np.testing.assert_allclose(cs.settle_point(c_l + 0.3 * d + 0.04 * across, p_WS, R_WS, 0.1), c_l + 0.3 * d,
                               atol=1e-12)
    # at (or beyond) an end: kept 10 % of the segment from it
    np.testing.assert_allclose(cs.settle_point(c_l + 0.02 * across, p_WS, R_WS, 0.1), c_l + 0.1 * d, atol=1e-12)
    np.testing.assert_allclose(cs.settle_point(c_r + 0.5 * d, p_WS, R_WS, 0.1), c_l + 0.9 * d, atol=1e-12)


def test_the_settle_fraction_of_a_step_follow_up_and_crossover():
    g = StabilizerGains(step=CaptureStepConfig(settle_fraction=0.4, follow_settle_fraction=0.1))
    assert cs.settle_fraction(CaptureStepState(phase=LANDED), g) == 0.4
    assert cs.settle_fraction(CaptureStepState(phase=LANDED, crossover=1), g) == 0.5
    assert cs.settle_fraction(CaptureStepState(phase=LANDED, follow=2), g) == 0.1


def test_the_path_after_a_follow_up_ends_at_its_settle_point_and_takes_as_long_as_its_length():
    p_WS, R_WS = soles(left=(0.35, 0.08))
    c_l, c_r = centre("left", p_WS), centre("right", p_WS)
    rest = c_l + np.array([-0.02, 0.01])
    state = CaptureStepState(phase=LANDED, p_waist_land=np.array([*rest, 0.7]), tilt_land=np.zeros(3),
                             com_rest=rest, settle_fraction=0.1, t=5.0)
    end = cs.to_world(landed_correction(state, np.zeros(3), 0.3, 0.28, 1.0, p_WS, R_WS), np.zeros(3))[:2]
    np.testing.assert_allclose(end, cs.settle_point(rest, p_WS, R_WS, 0.1), atol=1e-9)
    assert np.linalg.norm(end - c_l) < 0.25 * np.linalg.norm(c_r - c_l)
    near = cs.settle_duration(rest, p_WS, R_WS, 1.0, 0.2, 0.1)
    assert near == pytest.approx(1.0 * max(math.sqrt(np.linalg.norm(end - rest) / 0.2), cs.SETTLE_SCALE[0]))
    assert near < cs.settle_duration(rest, p_WS, R_WS, 1.0, 0.2)


def test_the_settle_takes_longer_for_a_longer_path_at_the_same_peak_acceleration():
    """The waist's path from the rest point to the soles' midpoint: ``nominal`` s for
    ``distance`` m, a path 4 times shorter in half the time, 2.25 times longer in 1.5
    times; the quintic's peak acceleration 5.77 D / T^2 is then the same. The factor
    stays within SETTLE_SCALE."""
    p_WS, R_WS = soles()
    mid = 0.5 * (centre("left", p_WS) + centre("right", p_WS))
    nominal, distance = 1.0, 0.2
    peaks = []
    for d, expected in ((0.2, 1.0), (0.05, 0.5), (0.45, 1.5)):
        rest = mid + np.array([d * 0.6, d * 0.8])
        T = cs.settle_duration(rest, p_WS, R_WS, nominal, distance)
        assert T == pytest.approx(expected)
        peaks.append(5.77 * d / T ** 2)
    np.testing.assert_allclose(peaks, peaks[0], rtol=1e-12)
    assert cs.settle_duration(mid + np.array([0.01, 0.0]), p_WS, R_WS, nominal, distance) == pytest.approx(
        nominal * cs.SETTLE_SCALE[0])
    assert cs.settle_duration(mid + np.array([0.0, 0.9]), p_WS, R_WS, nominal, distance) == pytest.approx(
        nominal * cs.SETTLE_SCALE[1])


def test_the_crouch_keeps_each_ankle_inside_its_pitch_range():
    """A 40 cm split stance lowered 12 cm for reach (``crouch_for_reach``'s most): with the
    waist upright above the middle, the rear (right) ankle would bend to -1.23 rad, past its
    -1.2 rad limit; the crouch is reduced, in 2.5 mm steps, until both ankles keep the
    margin (0.1 rad) inside their ranges, and not further. A crouch that fits is kept."""
    from systems.balance.leg_ik import leg_ik
    p_WS, R_WS = soles(left=(0.40, 0.09), right=(0.0, -0.09))
    mid = cs.soles_midpoint(p_WS, R_WS)
    waist = np.array([*mid, 0.686])
    limits = {s: (-1.2, 0.7) for s in ("left", "right")}
    assert cs.crouch_for_reach(p_WS, R_WS, 0.686) == 0.12

    def rear_ankle(crouch):
        return leg_ik("right", waist - [0.0, 0.0, crouch], np.eye(3), p_WS["right"], R_WS["right"])[4]

    assert rear_ankle(0.12) < -1.2
    crouch = cs.crouch_within_ankle_range(0.12, waist, np.eye(3), p_WS, R_WS, limits, 0.1)
    assert 0.03 < crouch < 0.12
    assert rear_ankle(crouch) >= -1.1 > rear_ankle(crouch + 0.0025)
    assert cs.crouch_within_ankle_range(0.02, waist, np.eye(3), p_WS, R_WS, limits, 0.1) == 0.02
    # no crouch keeps the margin: none at all
    assert cs.crouch_within_ankle_range(0.12, waist, np.eye(3), p_WS, R_WS, {s: (-0.5, 0.7) for s in limits},
                                        0.1) == 0.0


def test_crouch_gives_either_leg_its_reach_with_the_waist_over_the_other_sole():
    from models.make_humanoid import ANKLE_HEIGHT, HIP_Y, HIP_Z, SHANK, THIGH
    waist = 0.7275
    p_WS, R_WS = soles()
    assert cs.crouch_for_reach(p_WS, R_WS, waist) == 0.0, "side by side: every leg reaches"
    p_WS, R_WS = soles(left=(0.34, 0.055))
    crouch = cs.crouch_for_reach(p_WS, R_WS, waist)
    assert 0.03 < crouch < 0.12
    # with the waist over one sole, the other leg's hip-to-ankle distance; the longer of
    # the two is then just 0.95 of the leg
    h = waist - crouch + HIP_Z - ANKLE_HEIGHT
    d_left = np.hypot(*(p_WS["left"][:2] - (centre("right", p_WS) + [0.0, HIP_Y])))
    d_right = np.hypot(*(p_WS["right"][:2] - (centre("left", p_WS) - [0.0, HIP_Y])))
    assert max(np.hypot(d_left, h), np.hypot(d_right, h)) == pytest.approx(0.95 * (THIGH + SHANK), abs=1e-9)
    p_WS, _ = soles(left=(1.0, 0.1))
    assert cs.crouch_for_reach(p_WS, R_WS, waist) == 0.12, "out of reach: the most it lowers"


# -- the crossover (rule 2): single support, a push toward the stance foot's outer side ----

def _single_left(com_y_speed_to, inside=None):
    """Left support; (inputs, com, v) with the capture point at y = ``com_y_speed_to``."""
    inp = inputs({"left": True, "right": False}, fz=(560.0, 0.0))
    com = np.array([0.0, 0.085, 0.765])
    omega = math.sqrt(G / com[2])
    return inp, com, np.array([0.0, (com_y_speed_to - com[1]) * omega, 0.0])


def test_crosses_over_only_beside_the_stance_sole_toward_its_outer_side():
    p_WS, R_WS = soles()
    c = centre("left", p_WS)
    outer = c[1] + 0.5 * (SOLE_Y["left"][1] - SOLE_Y["left"][0])
    margin = 0.03
    assert cs.crosses_over(np.array([c[0], outer - 0.02]), "right", "left", p_WS, R_WS, margin)
    assert cs.crosses_over(np.array([c[0], outer + 0.05]), "right", "left", p_WS, R_WS, margin)
    assert not cs.crosses_over(np.array([c[0], outer - 0.04]), "right", "left", p_WS, R_WS, margin)
    # toward the free foot, or far ahead of the sole: an ordinary step catches it
    assert not cs.crosses_over(np.array([c[0], c[1] - 0.1]), "right", "left", p_WS, R_WS, margin)
    assert not cs.crosses_over(np.array([c[0] + 0.3, outer]), "right", "left", p_WS, R_WS, margin)
    # mirrored: right support, the left foot crosses toward -y
    right_outer = centre("right", p_WS)[1] - 0.07
    assert cs.crosses_over(np.array([0.0, right_outer - 0.01]), "left", "right", p_WS, R_WS, margin)


def test_a_crossover_lands_ahead_of_the_stance_sole_and_beyond_its_outer_edge():
    p_WS, R_WS = soles()
    c = centre("left", p_WS)
    outer = c[1] + 0.07
    xi = np.array([c[0], outer + 0.02])
    land = cs.crossover_landing_point(xi, 3.6, "right", "left", p_WS, R_WS, step_time=0.3, overshoot=0.02,
                                      max_length=0.45, gap=0.03)
    assert land[0] - c[0] == pytest.approx(SOLE_LENGTH + 0.03), "a sole length plus the gap ahead, no more"
    xi_T = outer + 0.02 * math.exp(3.6 * 0.3) + 0.02
    assert land[1] == pytest.approx(xi_T), "across: the predicted capture point"
    # the two soles' plan views do not overlap
    left = sole_polygon("left", p_WS["left"], R_WS["left"])
    crossed = sole_polygon("right", np.r_[land - sole_center("right"), 0.0], np.eye(3))
    assert crossed[:, 0].min() > left[:, 0].max()
    # a farther capture point is limited to step.max_length, shortening the step across only
    far = cs.crossover_landing_point(np.array([c[0], outer + 0.2]), 3.6, "right", "left", p_WS, R_WS,
                                     step_time=0.3, overshoot=0.02, max_length=0.45, gap=0.03)
    assert np.hypot(*(far - c)) == pytest.approx(0.45)
    assert far[0] - c[0] == pytest.approx(SOLE_LENGTH + 0.03)


def test_the_early_margin_is_wider_at_a_side_edge_in_double_support():
    """Double support: ``step.early_margin_side`` (6 cm) with the capture point nearest
    the polygon's left or right side, 3 cm nearest its front or back; single support: 3 cm
    everywhere. The side is the soles' y axis, not W's: turned by 90 deg, the soles'
    front edge is W's side."""
    g = StabilizerGains()
    double = inputs({"left": True, "right": True})
    outer = 0.095 + SOLE_Y["left"][1]
    assert cs.early_margin(g, np.array([0.0, outer - 0.01]), double, True) == g.step.early_margin_side
    assert cs.early_margin(g, np.array([0.0, -outer + 0.01]), double, True) == g.step.early_margin_side
    assert cs.early_margin(g, np.array([SOLE_X[1] - 0.01, 0.0]), double, True) == g.step.early_margin
    assert cs.early_margin(g, np.array([SOLE_X[0] + 0.01, 0.0]), double, True) == g.step.early_margin
    single = inputs({"left": True, "right": False})
    assert cs.early_margin(g, np.array([0.0, outer - 0.01]), single, False) == g.step.early_margin
    turned = inputs({"left": True, "right": True})
    R = rot_z(math.pi / 2)
    turned.R_WS = {"left": R, "right": R}
    turned.p_WS = {"left": np.array([-0.095, 0.0, 0.0]), "right": np.array([0.095, 0.0, 0.0])}
    front = np.array([0.0, SOLE_X[1] - 0.01])
    assert cs.early_margin(g, front, turned, True) == g.step.early_margin
    assert g.step.early_margin_side > g.step.early_margin


def test_update_crosses_over_in_single_support_only_close_to_the_outer_edge():
    """The capture point 5 mm inside the left sole's outer edge (left support): the right
    foot crosses over, on the longer crossover swing; 2 cm inside the ankle rides it out.
    Without the crossover, or in double support, no crossover."""
    g = StabilizerGains()
    edge = 0.095 + SOLE_Y["left"][1]
    inp, com, v = _single_left(edge - 0.005)
    state = cs.update(g, CaptureStepState(), inp, com, v, 0.005)
    assert state.phase == SWING and state.swing_side == "right" and state.crossover == 1
    assert cs.swing_duration(g, state.crossover) == g.step.crossover_time
    crossed = sole_polygon("right", state.p_land, np.eye(3))
    assert crossed[:, 1].max() > edge + cs.MIN_STEP_REACH, "the crossed sole reaches beyond the outer edge"
    assert crossed[:, 0].min() > SOLE_X[1], "ahead of the stance toe"
    inp, com, v = _single_left(edge - 0.02)
    assert cs.update(g, CaptureStepState(), inp, com, v, 0.005).phase == IDLE
    inp, com, v = _single_left(edge - 0.005)
    assert cs.update(StabilizerGains(step=CaptureStepConfig(crossover=False)), CaptureStepState(), inp, com, v, 0.005).phase == IDLE
    double = inputs({"left": True, "right": True}, fz=(560.0, 5.0))
    state = cs.update(g, CaptureStepState(), double, com, v, 0.005)
    assert state.phase == SWING and state.crossover == 0 and state.swing_side == "left"
    assert cs.swing_duration(g, state.crossover) == g.step.swing_time


def test_a_crossover_swing_passes_in_front_of_the_stance_foot():
    """Sampled over the swing, the swing sole keeps 1.5 cm from the stance sole in plan
    view (the foot lags its path by a few mm): it is ahead of the stance toe before it
    reaches the stance sole's inner side, for a short and for the longest crossover."""
    g = StabilizerGains()
    edge = 0.095 + SOLE_Y["left"][1]
    for out in (0.0, 0.2):
        inp, com, v = _single_left(edge + out)
        state = cs.update(g, CaptureStepState(), inp, com, v, 0.005)
        assert state.crossover == 1
        T = cs.swing_duration(g, state.crossover)
        left = sole_polygon("left", inp.p_WS["left"], np.eye(3))
        for t in np.linspace(0.0, T, 141):
            state.t = t
            right = sole_polygon("right", swing_position(state, T, g.step.swing_height), np.eye(3))
            ahead = right[:, 0].min() - left[:, 0].max()
            beside = max(left[:, 1].min() - right[:, 1].max(), right[:, 1].min() - left[:, 1].max())
            assert max(ahead, beside) > 0.015, (out, t)
    state.t = T
    np.testing.assert_allclose(swing_position(state, T, g.step.swing_height), state.p_land, atol=1e-12)


def test_within_hip_roll_keeps_the_leg_inside_the_roll_range_and_its_height():
    hip = np.array([0.0, -0.05, 0.6])
    inside = np.array([0.1, 0.0, 0.1])
    np.testing.assert_array_equal(cs.within_hip_roll(hip, np.eye(3), inside, (-0.6, 0.35)), inside)
    out = cs.within_hip_roll(hip, np.eye(3), np.array([0.2, 0.3, 0.1]), (-0.6, 0.35))
    assert math.atan2(out[1] - hip[1], hip[2] - out[2]) == pytest.approx(0.35)
    assert out[0] == pytest.approx(0.2) and out[2] == pytest.approx(0.1), "moved sideways only"
    # in a rolled waist's axes: the same leg roll relative to the waist
    R = rot_x(-0.1)
    out = cs.within_hip_roll(hip, R, np.array([0.2, 0.3, 0.1]), (-0.6, 0.35))
    d = R.T @ (out - hip)
    assert math.atan2(d[1], -d[2]) == pytest.approx(0.35)


def test_the_crossover_lean_moves_the_waist_ahead_along_the_stance_sole():
    state = CaptureStepState(phase=SWING, yaw_land=np.array([0.0, 0.5]))
    assert np.allclose(cs.crossover_lean(state, 0.3, 0.06), 0.0)
    state.t = 0.3
    np.testing.assert_allclose(cs.crossover_lean(state, 0.3, 0.06), 0.06 * np.array([math.cos(0.5), math.sin(0.5), 0.0]))


def test_the_crossover_reach_scale_grows_with_the_plan_across_the_stance_sole():
    """0 up to ``start`` m across the stance sole (its own y axis, whatever its yaw), 1
    from ``start + span`` on, linear between; the distance along the sole does not count."""
    yaw = 0.4
    R, p_stance = rot_z(yaw), np.array([0.3, -0.2, 0.0])
    x_axis, y_axis = R[:2, 0], R[:2, 1]

    def scale(across, ahead=0.25):
        p_land = np.r_[p_stance[:2] + ahead * x_axis + across * y_axis, 0.0]
        return cs.crossover_reach_scale(p_land, p_stance, R, 0.12, 0.1)

    assert scale(0.10) == 0.0 and scale(0.12) == 0.0
    assert scale(0.17) == pytest.approx(0.5)
    assert scale(-0.17) == pytest.approx(0.5)          # a left foot crossing to -y
    assert scale(0.22) == pytest.approx(1.0) and scale(0.40) == 1.0
    assert scale(0.17, ahead=0.0) == pytest.approx(scale(0.17, ahead=0.4))


def test_a_crossover_aimed_far_across_lands_farther_ahead():
    """The crossed heel lands ``crossover_gap`` ahead of the stance toe, up to
    ``crossover_gap_far`` more as the plan lies beyond ``crossover_far`` across the
    stance sole (the foot lands short of such a plan, and the stance sole yaws)."""
    g = StabilizerGains()
    inp = inputs({"left": True, "right": False}, fz=(600.0, 0.0))
    c_stance = sole_centre("left", inp.p_WS["left"], inp.R_WS["left"])
    scales = []
    for across in (0.05, 0.08, 0.09, 0.1, 0.12):
        p = cs._landing_origin(g, c_stance + np.array([0.0, across]), 3.6, "right", inp, 0.35, False, True)
        far = cs.crossover_reach_scale(p, inp.p_WS["left"], inp.R_WS["left"],
                                       g.step.crossover_far, g.step.crossover_far_span)
        ahead = p[0] + sole_center("right")[0] - c_stance[0]
        assert ahead == pytest.approx(SOLE_X[1] - SOLE_X[0] + g.step.crossover_gap + far * g.step.crossover_gap_far)
        scales.append(far)
    assert scales[0] == 0.0 and scales[-1] == 1.0 and 0.0 < scales[2] < 1.0
    assert scales == sorted(scales)


def _crossed(follow=0, follow_t=0.0):
    """Landed after a crossover on the left foot: the right foot crossed to (0.28, 0.18),
    the left one at (0, 0.095)."""
    return CaptureStepState(phase=LANDED, side=1, t=0.05, crossover=1, p_land=np.array([0.28, 0.18, -0.005]),
                            p_stance=np.array([0.0, 0.095, 0.0]), yaw_land=np.array([0.02, -0.01]),
                            follow=follow, follow_t=follow_t, follow_start=np.array([0.0, 0.095, 0.0]),
                            follow_land=np.array([0.1, 0.35, -0.01]))


def _outside_beside_the_crossed_foot():
    """The CoM at rest 4 cm beyond the crossed foot's outer (left) edge, behind its heel."""
    return np.array([0.2, 0.30, 0.75]), np.zeros(3)


def test_the_follow_up_step_waits_for_the_stance_foot_to_come_off_the_ground():
    g = StabilizerGains()
    com, v = _outside_beside_the_crossed_foot()
    loaded = cs.update(g, _crossed(), inputs({"left": True, "right": True}, fz=(300.0, 300.0)), com, v, 0.005)
    assert loaded.follow == 0 and loaded.phase == LANDED and loaded.side == 1
    # inside the crossed stance, nothing to catch
    inside = cs.update(g, _crossed(), inputs({"left": True, "right": True}, fz=(0.0, 600.0)),
                       np.array([0.2, 0.2, 0.75]), v, 0.005)
    assert inside.follow == 0
    # 5 mm outside is enough: the crossed stance cannot stop it
    just_out = cs.update(g, _crossed(), inputs({"left": True, "right": True}, fz=(0.0, 600.0)),
                         np.array([0.2, 0.265, 0.75]), v, 0.005)
    assert just_out.follow == 1
    g.step.follow_step = False
    assert cs.update(g, _crossed(), inputs({"left": True, "right": True}, fz=(0.0, 600.0)), com, v, 0.005).follow == 0


def test_the_follow_up_step_steps_the_lifted_stance_foot_out_toward_the_capture_point():
    g = StabilizerGains()
    com, v = _outside_beside_the_crossed_foot()
    new = cs.update(g, _crossed(), inputs({"left": True, "right": True}, fz=(0.0, 600.0)), com, v, 0.005)
    assert new.follow == 1 and new.follow_t == 0.0
    np.testing.assert_array_equal(new.follow_start, [0.0, 0.095, 0.0])
    # on its own side of the crossed foot, at least step.min_width beside it, under the capture point
    centre = new.follow_land[:2] + sole_center("left")
    assert centre[1] - (0.18 + sole_center("right")[1]) >= g.step.min_width - 1e-9
    assert distance_inside_polygon(com[:2], sole_polygon("left", new.follow_land, rot_z(-0.01))) > 0.0
    assert new.follow_land[2] == pytest.approx(-0.005 - g.step.press)
    assert new.side == 1 and new.crossover == 1, "the crossover's landed phase goes on"


def test_the_follow_up_swing_backs_off_behind_the_crossed_heel():
    """Its toe ``FOLLOW_CLEARANCE`` behind the crossed heel along the crossed sole's x
    axis; no back-off once it already is; the path goes back first, then across."""
    R = rot_z(0.0)
    toe, heel = SOLE_X[1], 0.28 + SOLE_X[0]
    back = cs.follow_back_off("left", np.zeros(3), R, "right", np.array([0.28, 0.18, 0.0]), R)
    assert back == pytest.approx(heel - cs.FOLLOW_CLEARANCE - toe)
    assert cs.follow_back_off("left", np.zeros(3), R, "right", np.array([0.5, 0.18, 0.0]), R) == 0.0
    state = CaptureStepState(phase=SWING, side=0, follow=1, follow_back=back, p_start=np.zeros(3),
                             p_land=np.array([0.1, 0.3, 0.0]), yaw_land=np.zeros(2))
    h_back = cs.FOLLOW_BACK_END * cs.HORIZONTAL_FRACTION * 0.2
    p = cs.swing_position(CaptureStepState(**{**state.__dict__, "t": h_back}), 0.2, 0.06)
    assert p[0] == pytest.approx(back, abs=1e-3) and p[1] < 0.3 * 0.5
    end = cs.swing_position(CaptureStepState(**{**state.__dict__, "t": 0.2}), 0.2, 0.06)
    np.testing.assert_allclose(end[:2], [0.1, 0.3])


def test_at_the_follow_up_touchdown_its_foot_is_the_steps_swing_foot():
    g = StabilizerGains()
    com, v = np.array([0.1, 0.3, 0.75]), np.zeros(3)
    swinging = cs.update(g, _crossed(follow=1, follow_t=0.05), inputs({"left": True, "right": True}, fz=(0.0, 600.0)),
                         com, v, 0.005)
    assert swinging.follow == 1 and swinging.follow_t == pytest.approx(0.055) and swinging.side == 1
    done = cs.update(g, _crossed(follow=1, follow_t=g.step.swing_time), inputs({"left": True, "right": True},
                                                                         fz=(0.0, 600.0)), com, v, 0.005)
    assert (done.follow, done.side, done.crossover, done.t, done.phase) == (2, 0, 0, 0.0, LANDED)
    np.testing.assert_allclose(done.p_land, [0.1, 0.35, -0.01])
    np.testing.assert_array_equal(done.p_stance, [0.28, 0.18, -0.005])
    np.testing.assert_array_equal(done.p_start, [0.0, 0.095, 0.0])
    np.testing.assert_array_equal(done.yaw_land, [-0.01, 0.02])
    # touched early (past half its swing): lands where it is
    early = cs.update(g, _crossed(follow=1, follow_t=0.6 * g.step.swing_time),
                      inputs({"left": True, "right": True}, fz=(200.0, 400.0)), com, v, 0.005)
    assert early.follow == 2
    assert early.p_land[1] < 0.35 and early.p_land[2] == pytest.approx(-0.01)


def test_an_unloaded_sole_reaches_down_by_a_fraction_of_its_height_above_its_ground():
    state = CaptureStepState(phase=LANDED, ground=np.array([0.0, -0.005]))
    assert cs.reach_down(state, "right", 0.015, 5.0, 20.0, 0.7) == pytest.approx(0.7 * 0.02)
    assert cs.reach_down(state, "left", 0.01, 5.0, 20.0, 0.7) == pytest.approx(0.007)
    assert cs.reach_down(state, "left", 0.01, 300.0, 20.0, 0.7) == 0.0, "a loaded sole stays"
    assert cs.reach_down(state, "left", -0.001, 0.0, 20.0, 0.7) == 0.0, "never below its ground"
    swinging = CaptureStepState(phase=SWING, ground=np.zeros(2))
    assert cs.reach_down(swinging, "left", 0.05, 0.0, 20.0, 0.7) == 0.0, "only after touchdown"


def test_the_lowering_follows_its_target_with_its_time_constant():
    # first order: a quarter of the way per 5 ms tick at 20 ms, never past the target
    assert cs.smooth_reach(0.0, 0.004, 0.005, 0.02) == pytest.approx(0.001)
    assert cs.smooth_reach(0.004, 0.0, 0.005, 0.02) == pytest.approx(0.003)
    assert cs.smooth_reach(0.004, 0.0, 0.005, 0.001) == 0.0
    h = 0.0
    for _ in range(40):   # 0.2 s: ten time constants
        h = cs.smooth_reach(h, 0.004, 0.005, 0.02)
    assert h == pytest.approx(0.004, rel=1e-4)


def test_the_ground_is_the_lowest_each_sole_has_been_since_the_trigger():
    idle, swing = CaptureStepState(), CaptureStepState(phase=SWING)
    np.testing.assert_allclose(cs.lowest_soles(idle, swing, [0.03, 0.001]), [0.03, 0.001])
    swing.ground = np.array([0.03, 0.001])
    later = CaptureStepState(phase=LANDED, ground=swing.ground)
    np.testing.assert_allclose(cs.lowest_soles(swing, later, [-0.004, 0.02]), [-0.004, 0.001])
    np.testing.assert_allclose(cs.lowest_soles(later, CaptureStepState(), [0.1, 0.1]), [0.0, 0.0])


def test_the_ground_height_is_the_plane_through_both_soles_sloped_along_the_line_between_them():
    p_WS, _ = soles()
    # a 3 deg lateral slope: the left sole 10 mm above the right one, 19 cm across
    z = [0.005, -0.005]
    slope = 0.01 / 0.19
    assert cs.ground_height(p_WS["right"][:2], p_WS, z, "right") == pytest.approx(-0.005)
    assert cs.ground_height(p_WS["left"][:2], p_WS, z, "right") == pytest.approx(0.005)
    # 28 cm beyond the left sole, and ahead of it (level across the line between the soles)
    assert cs.ground_height([0.2, 0.375], p_WS, z, "left") == pytest.approx(0.005 + 0.28 * slope)
    assert cs.ground_height([0.3, -0.095], p_WS, z, "left") == pytest.approx(-0.005)
    # flat ground
    assert cs.ground_height([0.2, 0.4], p_WS, [0.0, 0.0], "right") == 0.0


def test_a_step_from_double_support_aims_below_the_ground_at_its_landing_point():
    g = StabilizerGains()
    inp = inputs({"left": True, "right": True})
    state = CaptureStepState(phase=SWING, side=0, t=0.0, p_start=inp.p_WS["left"].copy(),
                             p_land=np.array([0.0, 0.3, -g.step.press]), double=1,
                             ground=np.array([0.005, -0.005]))
    com, v = np.array([0.0, 0.05, 0.7]), np.array([0.0, 0.6, 0.0])
    new = cs.update(g, state, inp, com, v, 0.005)
    expected = cs.ground_height(new.p_land[:2], inp.p_WS, state.ground, "right") - g.step.press
    assert new.p_land[1] > 0.2 and new.p_land[2] == pytest.approx(expected)
    assert new.p_land[2] > 0.005        # uphill of the left sole, not at the stance sole's height
    # from single support the stance sole's height (no plane to measure)
    single = cs.update(g, dataclasses.replace(state, double=0), inp, com, v, 0.005)
    assert single.p_land[2] == pytest.approx(-g.step.press)


def test_a_forward_push_on_a_symmetric_stance_swings_the_left_foot_whatever_the_rounding():
    p_WS, R_WS = soles()
    support = {"left": True, "right": True}
    xi = np.array([0.15, 0.0])
    for fz in ({"left": 301.0, "right": 301.0 + 1e-9}, {"left": 301.0 + 1e-9, "right": 301.0}):
        assert choose_swing_side(xi, support, p_WS, R_WS, fz) == "left"
    assert choose_swing_side(xi, support, p_WS, R_WS, {"left": 320.0, "right": 280.0}) == "right"


def test_a_soft_swing_rises_as_before_and_comes_down_with_no_vertical_speed():
    state = CaptureStepState(phase=SWING, p_start=np.array([0.0, 0.1, 0.0]), p_land=np.array([0.1, 0.3, -0.005]))
    T, h, dt = 0.2, 0.06, 1e-4

    def z(t, soft):
        state.t = t
        return swing_position(state, T, h, soft=soft)[2]

    for soft in (False, True):
        assert z(0.5 * T, soft) == pytest.approx(0.5 * (0.0 - 0.005) + h, abs=1e-9)
        assert z(T, soft) == pytest.approx(-0.005)
        np.testing.assert_allclose(swing_position(state, T, h, soft=soft)[:2], [0.1, 0.3])
    for t in (0.02, 0.05, 0.08):
        assert z(t, True) == pytest.approx(z(t, False))
    assert z(0.75 * T, True) < z(0.75 * T, False) - 0.005
    # the sin bump ends at h pi / T = 0.94 m/s downward, the soft one at rest
    assert (z(T, False) - z(T - dt, False)) / dt == pytest.approx(-h * math.pi / T, rel=1e-2)
    assert abs((z(T, True) - z(T - dt, True)) / dt) < 1e-2


def test_the_follow_up_step_starts_with_the_capture_point_just_inside_the_soles_hull():
    g = StabilizerGains()
    p_WS, R_WS = cs.landed_soles(_crossed())
    xi = np.array([0.2, 0.255])       # just inside the outer edge (5 mm outside: test above)
    inside = distance_inside_polygon(xi, cs.soles_hull(p_WS, R_WS))
    assert 0.0 < inside < g.step.follow_margin
    lifted = inputs({"left": True, "right": True}, fz=(0.0, 600.0))
    com, v = np.r_[xi, 0.75], np.zeros(3)
    assert cs.update(g, _crossed(), lifted, com, v, 0.005).follow == 1
    g.step.follow_margin = 0.5 * inside
    assert cs.update(g, _crossed(), lifted, com, v, 0.005).follow == 0


def test_a_step_across_the_stance_sole_may_reach_farther_than_one_along_it():
    """The landing offset from the stance sole's centre is kept within the ellipse of
    semi-axes max_length (along the sole) and max_width (across)."""
    p_WS, R_WS = soles()
    kw = dict(step_time=0.2, overshoot=0.0, max_length=0.45, max_width=0.52, min_width=0.16)
    c_right = centre("right", p_WS)
    omega = 3.6
    across = landing_point(c_right + [0.0, 2.0], omega, "left", "right", p_WS, R_WS, **kw)
    np.testing.assert_allclose(across - c_right, [0.0, 0.52], atol=1e-9)
    ahead = landing_point(c_right + [2.0, 0.0], omega, "left", "right", p_WS, R_WS, **kw)
    assert ahead[0] - c_right[0] == pytest.approx(0.45) and ahead[1] - c_right[1] >= 0.0
    diagonal = landing_point(c_right + [1.0, 1.0], omega, "left", "right", p_WS, R_WS, **kw)
    dx, dy = diagonal - c_right
    assert (dx / 0.45) ** 2 + (dy / 0.52) ** 2 == pytest.approx(1.0)
    free = landing_point(c_right + [1.0, 1.0], omega, "left", "right", p_WS, R_WS,
                         **dict(kw, max_length=10.0, max_width=10.0)) - c_right
    assert dx * free[1] - dy * free[0] == pytest.approx(0.0, abs=1e-12)   # scaled along the unclipped plan
    # without max_width the limit is the circle of max_length
    kw.pop("max_width")
    np.testing.assert_allclose(landing_point(c_right + [0.0, 2.0], omega, "left", "right", p_WS, R_WS, **kw)
                               - c_right, [0.0, 0.45], atol=1e-9)
    # and the default gains reach 7 cm farther across than along
    g = StabilizerGains()
    assert g.step.max_width - g.step.max_length == pytest.approx(0.07)


def test_uphill_the_swing_height_follows_the_foot_across_the_rising_ground():
    """Landing higher than it started, the sole's height keeps pace with its horizontal
    blend, so that it stays step_height sin(pi s) above the straight line under the foot;
    level or downhill the height follows the whole swing's blend."""
    T, h = 0.2, 0.03
    up = CaptureStepState(phase=SWING, p_start=np.array([0.0, 0.09, 0.005]), p_land=np.array([0.0, 0.44, 0.023]))
    down = CaptureStepState(phase=SWING, p_start=np.array([0.0, 0.09, 0.005]), p_land=np.array([0.0, 0.44, -0.013]))
    for t in (0.03, 0.06, 0.1, 0.15):
        up.t = down.t = t
        s = t / T
        p = swing_position(up, T, h)
        progress = (p[1] - 0.09) / 0.35                   # the horizontal blend's progress
        assert p[2] == pytest.approx(0.005 + progress * 0.018 + h * math.sin(math.pi * s), abs=1e-12)
        q = swing_position(down, T, h)
        assert q[2] == pytest.approx(0.005 + cs._quintic(s) * -0.018 + h * math.sin(math.pi * s), abs=1e-12)
    up.t = 0.5 * T
    assert swing_position(up, T, h)[2] > 0.005 + cs._quintic(0.5) * 0.018 + h + 0.004   # 4 mm more clearance
    for t, z in ((0.0, 0.005), (T, 0.023)):
        up.t = t
        assert swing_position(up, T, h)[2] == pytest.approx(z)


def test_a_step_to_the_side_swings_higher_than_one_ahead():
    state = CaptureStepState(phase=SWING, p_start=np.array([0.0, 0.095, 0.0]), yaw_land=np.zeros(2))
    state.p_land = np.array([0.4, 0.095, -0.005])             # ahead, in its own track
    assert cs.swing_apex(state, 0.02, 0.035) == pytest.approx(0.02)
    state.p_land = np.array([0.0, 0.45, -0.005])              # straight to the side
    assert cs.swing_apex(state, 0.02, 0.035) == pytest.approx(0.035)
    state.p_land = np.array([0.2, 0.295, -0.005])             # 45 deg: half way
    assert cs.swing_apex(state, 0.02, 0.035) == pytest.approx(0.0275)
    # "across" is across the stance sole: yawed 90 deg, the same step is along it
    state.yaw_land = np.array([0.0, 0.5 * math.pi])
    state.p_land = np.array([0.0, 0.45, -0.005])
    assert cs.swing_apex(state, 0.02, 0.035) == pytest.approx(0.02)
    state.yaw_land, state.crossover = np.zeros(2), 1           # a crossover keeps step.swing_height
    assert cs.swing_apex(state, 0.02, 0.035) == pytest.approx(0.02)


def test_the_apex_of_a_foot_put_down_about_where_it_is_does_not_jump_as_its_landing_turns():
    """A step shorter than ``SHORT_STEP``: its direction weights the apex by the share of
    ``SHORT_STEP`` instead of the step's own length, so a landing re-aimed by a few mm,
    from straight ahead to straight across, moves the apex by at most (|d| / SHORT_STEP)^2
    of the two heights' difference, and a vanishing step swings ``step_height`` high."""
    state = CaptureStepState(phase=SWING, p_start=np.array([0.0, -0.098, 0.0]), yaw_land=np.zeros(2))
    apexes = []
    for angle in np.linspace(0.0, 0.5 * math.pi, 7):
        state.p_land = state.p_start + 0.008 * np.array([math.cos(angle), math.sin(angle), 0.0])
        apexes.append(cs.swing_apex(state, 0.02, 0.035))
    assert max(apexes) - min(apexes) <= 0.015 * (0.008 / cs.SHORT_STEP) ** 2 + 1e-12
    state.p_land = state.p_start.copy()
    assert cs.swing_apex(state, 0.02, 0.035) == pytest.approx(0.02)
    # from SHORT_STEP on the share is the step's own: straight across swings the side's apex
    state.p_land = state.p_start + np.array([0.0, cs.SHORT_STEP, 0.0])
    assert cs.swing_apex(state, 0.02, 0.035) == pytest.approx(0.035)


def test_a_landing_is_re_aimed_until_the_soles_blend_toward_it_is_at_its_peak_speed():
    """``retarget_end``: the horizontal speed of a step's planned path (``swing_position``,
    landing fixed) peaks at that fraction of the swing, within a tick; past it the sole
    decelerates and its landing is held. A crossover is re-aimed longer."""
    T, dt = 0.2, 0.0025
    state = CaptureStepState(phase=SWING, p_start=np.array([0.0, 0.1, 0.0]), p_land=np.array([0.05, 0.35, 0.0]),
                             yaw_land=np.zeros(2))
    times = np.arange(0.0, T + dt, dt)
    xy = []
    for t in times:
        state.t = t
        xy.append(swing_position(state, T, 0.0)[:2])
    speed = np.linalg.norm(np.diff(np.array(xy), axis=0), axis=1) / dt
    t_peak = times[int(np.argmax(speed))] + 0.5 * dt
    assert abs(t_peak - cs.retarget_end(state) * T) <= dt
    state.crossover = 1
    assert cs.retarget_end(state) > cs.retarget_end(dataclasses.replace(state, crossover=0))


def test_in_double_support_the_early_trigger_waits_for_a_push_not_a_weight_shift():
    """The capture point at rest 4 cm inside the left sole's outer edge, within the side
    margin: with the reference ZMP in the middle (a push) the left foot steps out; with it
    on the left sole (the operator's weight shift, as in Experiment 2) nothing; 3 cm
    outside the edge the foot steps wherever the reference is."""
    g = StabilizerGains()
    outer = 0.095 + SOLE_Y["left"][1]
    com = np.array([0.0, outer - 0.04, 0.765])
    pushed_inp = inputs({"left": True, "right": True})
    state = cs.update(g, CaptureStepState(), pushed_inp, com, np.zeros(3), 0.005)
    assert state.phase == SWING and state.swing_side == "left"
    shift = inputs({"left": True, "right": True})
    shift.zmp_ref = centre("left", shift.p_WS)
    assert np.hypot(*(com[:2] - shift.zmp_ref)) < g.step.early_push
    assert cs.update(g, CaptureStepState(), shift, com, np.zeros(3), 0.005).phase == IDLE
    outside = np.array([0.0, outer + 0.03, 0.765])
    assert cs.update(g, CaptureStepState(), shift, outside, np.zeros(3), 0.005).phase == SWING
    # in single support the reference is on the sole: the early trigger does not wait
    single = inputs({"left": True, "right": False}, fz=(560.0, 0.0))
    single.zmp_ref = centre("left", single.p_WS)
    toe = np.array([SOLE_X[1] - 0.01, 0.095, 0.765])
    assert np.hypot(*(toe[:2] - single.zmp_ref)) > g.step.early_push
    assert not cs.pushed(g, single.zmp_ref + [0.01, 0.0], single)


def test_a_swing_from_double_support_waits_at_its_start_until_the_stance_sole_carries_the_lift_load():
    """From double support a foot lifts only while the other carries ``step.lift_load``:
    the swing's clock stays at 0 (its foot down, a support foot of every law) until then,
    unless xi has left the support polygon (a wait would be a fall); from single support
    it does not wait."""
    g = StabilizerGains()
    assert g.step.lift_gate, "on by default"
    start = CaptureStepState(phase=SWING, side=0, t=0.0, p_start=np.array([0.0, 0.095, 0.0]),
                             p_land=np.array([0.0, 0.35, -g.step.press]), double=1)
    com, v = np.array([0.0, 0.05, 0.75]), np.array([0.0, 0.2, 0.0])
    both = {"left": True, "right": True}
    xi, _ = cs.capture_point(com, v)
    assert 0.0 < cs.support_margin(xi, inputs(both), HUMANOID), "xi inside the polygon"
    unloaded = inputs(both, fz=(560.0, 0.5 * g.step.lift_load))
    waiting = cs.update(g, start, unloaded, com, v, 0.005)
    assert waiting.phase == SWING and waiting.t == 0.0 and cs.waiting_to_lift(waiting, g)
    loaded = inputs(both, fz=(460.0, g.step.lift_load))
    lifting = cs.update(g, waiting, loaded, com, v, 0.005)
    assert lifting.t == pytest.approx(0.005) and not cs.waiting_to_lift(lifting, g)
    # once lifted, the clock runs whatever the stance carries
    assert cs.update(g, lifting, unloaded, com, v, 0.005).t == pytest.approx(0.010)
    # xi outside the polygon: the foot steps out at once
    fast = np.array([0.0, 0.5, 0.0])
    assert cs.support_margin(cs.capture_point(com, fast)[0], inputs(both), HUMANOID) < 0.0
    assert cs.update(g, start, unloaded, com, fast, 0.005).t == pytest.approx(0.005)
    # from single support: no wait
    single = dataclasses.replace(start, double=0)
    assert not cs.waiting_to_lift(single, g)
    assert cs.update(g, single, unloaded, com, v, 0.005).t == pytest.approx(0.005)
    g.step.lift_gate = False
    assert cs.update(g, start, unloaded, com, v, 0.005).t == pytest.approx(0.005)


def test_the_follow_up_step_waits_for_the_crossed_foot_to_carry_the_lift_load():
    g = StabilizerGains(step=CaptureStepConfig(lift_gate=True))
    com, v = _outside_beside_the_crossed_foot()
    both_light = inputs({"left": True, "right": True}, fz=(0.0, 0.5 * g.step.lift_load))
    assert cs.update(g, _crossed(), both_light, com, v, 0.005).follow == 0
    crossed_loaded = inputs({"left": True, "right": True}, fz=(0.0, g.step.lift_load))
    assert cs.update(g, _crossed(), crossed_loaded, com, v, 0.005).follow == 1


@pytest.mark.parametrize("phase, crossover, t, expected", [
    (SWING, 0, 0.10, 0.0),      # in the air: no yield
    (LANDED, 0, 0.0, 0.7),      # at touchdown: the full fraction ...
    (LANDED, 0, 0.06, 0.7),     # ... for landing_yield_time
    (LANDED, 0, 0.09, 0.35),    # then linearly back ...
    (LANDED, 0, 0.12, 0.0),     # ... to none over as long again
    (LANDED, 1, 0.0, 0.7),      # a crossed leg on its first contact's tick ...
    (LANDED, 1, 0.01, 0.0),     # ... not after it until its follow-up step swings
    (IDLE, 0, 0.01, 0.0),
])
def test_the_landing_leg_yields_for_a_while_after_touchdown(phase, crossover, t, expected):
    state = CaptureStepState(phase=phase, crossover=crossover, t=t + 0.2, contact_t=t)
    assert cs.landing_yield(state, 0.7, 0.06) == pytest.approx(expected, abs=1e-12)
    assert cs.landing_yield(state, 0.0, 0.06) == 0.0
    # a swing that ended above the ground: the leg reaches down at full stiffness
    assert cs.landing_yield(dataclasses.replace(state, contact_t=-1.0), 0.7, 0.06) == 0.0
    # the crossed leg through a crossover's follow-up swing, not once the follow-up has landed
    if not crossover:
        swinging = dataclasses.replace(state, crossover=1, follow=1)
        assert cs.landing_yield(swinging, 0.7, 0.06) == cs.landing_yield(state, 0.7, 0.06)
    assert cs.landing_yield(dataclasses.replace(state, crossover=0, follow=2), 0.7, 0.06) == 0.0


def test_only_a_crossed_leg_yields_at_once():
    landed = CaptureStepState(phase=LANDED, side=1, t=0.1, contact_t=0.02)
    assert not cs.yields_at_once(landed)
    assert cs.yields_at_once(dataclasses.replace(landed, crossover=1))
    assert cs.yields_at_once(dataclasses.replace(landed, crossover=1, follow=1))


def test_the_crossed_foots_contact_is_timed_through_the_follow_up_swing():
    """The yield's clock (``contact_t``) runs from the crossed sole's first contact while
    the follow-up step swings, so that the crossed leg yields through it."""
    g = StabilizerGains()
    com, v = _outside_beside_the_crossed_foot()
    crossed_loaded = inputs({"left": True, "right": True}, fz=(0.0, g.step.lift_load))
    first = cs.update(g, _crossed(), crossed_loaded, com, v, 0.005)
    assert first.follow == 1 and first.contact_t == 0.0
    later = cs.update(g, first, crossed_loaded, com, v, 0.005)
    assert later.follow == 1 and later.contact_t == pytest.approx(0.005)


def test_a_yielding_leg_is_commanded_between_its_target_and_where_it_is():
    target, measured = np.array([0.1, -0.2, 0.3]), np.array([0.2, -0.1, 0.0])
    np.testing.assert_allclose(cs.yielded(target, measured, 0.0), target)
    np.testing.assert_allclose(cs.yielded(target, measured, 0.7), target + 0.7 * (measured - target))
    # the PD's spring, kp (q_cmd - q), keeps 1 - fraction of its pull toward the target
    np.testing.assert_allclose(cs.yielded(target, measured, 0.7) - measured, 0.3 * (target - measured))


def test_the_landing_contact_clock_starts_when_the_landed_sole_first_carries_contact_force():
    """After the swing's end the landing sole may still be in the air (the ground was
    lower than planned): ``contact_t`` stays -1 until it carries ``contact_force``, then
    counts up whatever the sole carries afterwards."""
    g = StabilizerGains()
    landed = CaptureStepState(phase=LANDED, side=0, t=0.0, p_start=np.array([0.0, 0.095, 0.0]),
                              p_land=np.array([0.0, 0.3, 0.0]))
    com, v = np.array([0.0, 0.15, 0.75]), np.zeros(3)
    in_air = inputs({"left": True, "right": True}, fz=(0.5 * g.contact_force, 560.0))
    on_ground = inputs({"left": True, "right": True}, fz=(2.0 * g.contact_force, 500.0))
    still = cs.update(g, landed, in_air, com, v, 0.005)
    assert still.contact_t == -1.0 and still.t == pytest.approx(0.005)
    touched = cs.update(g, still, on_ground, com, v, 0.005)
    assert touched.contact_t == 0.0
    assert cs.update(g, touched, in_air, com, v, 0.005).contact_t == pytest.approx(0.005)


def test_the_state_vector_has_one_named_column_range_per_field_and_round_trips():
    names = [f.name for f in dataclasses.fields(CaptureStepState)]
    cols = CaptureStepState.columns()
    assert list(cols) == names
    assert cols["phase"].start == 0 and max(c.stop for c in cols.values()) == CaptureStepState.SIZE
    state = CaptureStepState(phase=LANDED, side=1, t=0.25, p_land=np.array([0.3, -0.1, -0.005]), follow=2,
                             reach=np.array([0.0, 0.004]), contact_t=0.015)
    x = state.to_vector()
    assert x.shape == (CaptureStepState.SIZE,)
    assert x[CaptureStepState.column("follow")] == 2 and x[CaptureStepState.column("contact_t")] == 0.015
    np.testing.assert_array_equal(x[cols["p_land"]], state.p_land)
    back = CaptureStepState.from_vector(x)
    np.testing.assert_array_equal(back.to_vector(), x)
    assert isinstance(back.phase, int) and isinstance(back.follow, int)
    with pytest.raises(ValueError, match="p_land spans columns"):
        CaptureStepState.column("p_land")


def test_on_a_narrow_sole_the_early_trigger_keeps_clear_of_the_sole_s_centre():
    """Single support: the early margin is at most early_fraction (0.5) of the support
    sole's inscribed half-width: the project model's sole (0.14 m wide) keeps the 3 cm
    margin, JVRC-1's (84 mm wide) gets 21 mm. On JVRC-1's right sole at rest, a capture
    point 15 mm inward of the sole centre (27 mm inside the edge) does not step; 25 mm
    inward (17 mm inside, within the margin, where the free foot can land beyond) does."""
    from models.robot_description import HUMANOID, JVRC1
    g = StabilizerGains()
    assert cs.sole_inradius("left", HUMANOID) == pytest.approx(0.07)
    assert cs.sole_inradius("right", JVRC1) == pytest.approx(0.042)
    single = {"left": False, "right": True}
    assert cs.early_margin(g, np.zeros(2), inputs(single), False, HUMANOID) == g.step.early_margin
    assert cs.early_margin(g, np.zeros(2), inputs(single), False, JVRC1) == pytest.approx(0.021)
    inp = inputs(single, fz=(0.0, 610.0), left=(0.0, 0.096), right=(0.0, -0.096))
    com = np.array([JVRC1.sole_center("right")[0], -0.096, 0.86])
    omega = math.sqrt(G / com[2])
    v = lambda dy: np.array([0.0, dy * omega, 0.0])  # noqa: E731
    assert cs.update(g, CaptureStepState(), inp, com, v(0.015), 0.005, JVRC1).phase == IDLE
    assert cs.update(g, CaptureStepState(), inp, com, v(0.025), 0.005, JVRC1).phase == SWING
