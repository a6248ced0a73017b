"""Tests of systems/balance/stabilizer_laws.py: each law's sign, rate and clamp on hand-made inputs.

No simulation: the soles are level (or yawed where said) at the standing stance's
placements, and the wrenches are those of a sole pressed at a chosen CoP, so every
expected rate is computed by hand from the module docstring's laws.
"""
import dataclasses

import numpy as np
import pytest

from systems.humanoid_model import SOLE_X, SOLE_Y, sole_center
from systems.balance.stabilizer_laws import (REFERENCE_AT_REST, SIDES, FootGains, ForceGains, InclinationGains, StabilizerGains,
                                     StabilizerInputs, StabilizerState, ZmpGains,
                                     clamp_into_sole, cop_targets, dcm_push_active, dcm_zmp_target, limit_joints,
                                     limit_rate, modified_poses, step, support_margin)
from systems.stepping.step_config import CaptureStepConfig
from systems.zmp import convex_hull, distance_inside_polygon, sole_polygon

DT = 0.005
G = StabilizerGains()
WEIGHT = 58.0 * 9.81
ANKLE = 0.105
P_WS = {"left": np.array([0.0, 0.095, 0.0]), "right": np.array([0.0, -0.095, 0.0])}
CENTRE = {s: P_WS[s][:2] + sole_center(s) for s in SIDES}   # level soles: sole axes = W axes
MID = 0.5 * (CENTRE["left"] + CENTRE["right"])


def rz(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def wrench(side, cop_local, f, R=np.eye(3)):
    """[torque; force] about the sole origin (W axes) of a normal force f at the sole-frame CoP."""
    r = R @ np.r_[cop_local, 0.0]
    force = R @ np.array([0.0, 0.0, f])
    return np.r_[np.cross(r, force), force]


def inputs(*, support=("left", "right"), cop=None, f=None, zmp=None, zmp_ref=None,
           waist_rpy=(0, 0, 0), waist_rate=(0, 0, 0), R=None):
    """Standing inputs: by default half the weight at each sole centre, ZMP at the midpoint."""
    cop = {s: sole_center(s) for s in SIDES} | (cop or {})
    f = {s: WEIGHT / 2 for s in SIDES} | (f or {})
    R = {s: np.eye(3) for s in SIDES} | (R or {})
    w = {s: wrench(s, cop[s], f[s], R[s]) for s in SIDES}
    if zmp is None:  # the measured ZMP of these wrenches
        tot = sum(f.values())
        zmp = sum(f[s] * (P_WS[s][:2] + (R[s] @ np.r_[cop[s], 0.0])[:2]) for s in SIDES) / tot if tot > 0 \
            else np.full(2, np.nan)
    return StabilizerInputs(
        zmp_ref=np.array(MID if zmp_ref is None else zmp_ref, float), waist_rpy_ref=np.zeros(3),
        support={s: s in support for s in SIDES}, wrench=w, zmp=np.asarray(zmp, float),
        waist_rpy=np.asarray(waist_rpy, float), waist_rate=np.asarray(waist_rate, float),
        R_WS=R, p_WS={s: P_WS[s].copy() for s in SIDES})


def zero_state():
    return StabilizerState()


def gains(**kw):
    return dataclasses.replace(StabilizerGains(), **kw)


# ---------------------------------------------------------------------------------------------
# rest

def test_consistent_standing_inputs_leave_every_offset_zero():
    new = step(G, zero_state(), inputs(), DT)
    np.testing.assert_allclose(new.phi, 0.0, atol=1e-15)
    np.testing.assert_allclose(new.dp, 0.0, atol=1e-15)
    for s in SIDES:
        np.testing.assert_allclose(new.ankle[s], 0.0, atol=1e-12)
        assert new.z[s] == 0.0
    assert abs(new.dz) < 1e-15


def test_step_does_not_modify_its_input_state():
    state = StabilizerState.from_vector(np.arange(13) * 1e-3)
    before = state.to_vector().copy()
    step(G, state, inputs(waist_rpy=(0.1, 0.1, 0), zmp=[-0.05, 0.02], cop={"left": [0.1, 0.0]}), DT)
    np.testing.assert_array_equal(state.to_vector(), before)


# ---------------------------------------------------------------------------------------------
# 1. body inclination

def test_waist_pitched_forward_commands_the_waist_back():
    e = 0.05  # measured pitch > 0 about +y: the waist leans forward
    new = step(G, zero_state(), inputs(waist_rpy=(0, e, 0)), DT)
    assert new.phi[1] < 0
    assert new.phi[1] == pytest.approx(-G.inclination.k * e * DT, rel=1e-12)
    assert new.phi[0] == 0.0
    # the commanded waist's z axis leans back (-x)
    p_B, R_B, _ = modified_poses(new, np.zeros(3), np.eye(3), P_WS, {s: np.eye(3) for s in SIDES}, ANKLE)
    assert R_B[0, 2] < 0
    np.testing.assert_allclose(R_B[0, 2], np.sin(new.phi[1]), rtol=1e-12)


def test_waist_rolled_left_commands_a_roll_right():
    e = 0.04  # roll > 0 about +x: the waist leans to its right (-y)... the correction has the opposite sign
    new = step(G, zero_state(), inputs(waist_rpy=(e, 0, 0)), DT)
    assert new.phi[0] == pytest.approx(-G.inclination.k * e * DT, rel=1e-12)
    assert new.phi[1] == 0.0


def test_inclination_rate_damping_and_leak():
    w = 0.5
    new = step(G, zero_state(), inputs(waist_rate=(0, w, 0)), DT)
    assert new.phi[1] == pytest.approx(-G.inclination.d * w * DT, rel=1e-12)
    state = zero_state()
    state.phi = np.array([0.02, -0.03])
    new = step(G, state, inputs(), DT)
    np.testing.assert_allclose(new.phi, state.phi * (1 - DT / G.inclination.T), rtol=1e-12)


def test_inclination_error_is_relative_to_the_reference_attitude():
    inp = inputs(waist_rpy=(0.1, 0.2, 0.3))
    inp.waist_rpy_ref = np.array([0.1, 0.2, -0.3])  # yaw is not controlled
    new = step(G, zero_state(), inp, DT)
    np.testing.assert_allclose(new.phi, 0.0, atol=1e-15)


# ---------------------------------------------------------------------------------------------
# 2. ZMP control

def test_zmp_behind_the_reference_moves_the_waist_forward():
    zmp = MID + [-0.04, 0.0]  # inside the polygon, 0.0675 m from its back edge
    assert support_margin(zmp, inputs()) > G.zmp_edge_margin
    # first tick: the filter starts at the measurement
    s1 = step(G, zero_state(), inputs(zmp=zmp), DT)
    np.testing.assert_array_equal(s1.zmp_f, zmp)
    np.testing.assert_allclose(s1.dp, G.zmp.k * (MID - zmp) * DT, rtol=1e-12)
    assert s1.dp[0] > 0 and s1.dp[1] == 0.0
    # next tick, a new measurement: the error is the *filtered* ZMP's
    zmp2 = MID + [-0.02, 0.01]
    s2 = step(G, s1, inputs(zmp=zmp2), DT)
    a = 1 - np.exp(-G.zmp.filter_double * DT)   # double support: the faster filter
    zmp_f = s1.zmp_f + a * (zmp2 - s1.zmp_f)
    np.testing.assert_allclose(s2.zmp_f, zmp_f, rtol=1e-12)
    np.testing.assert_allclose(s2.dp, s1.dp + DT * (G.zmp.k * (MID - zmp_f) - s1.dp / G.zmp.T), rtol=1e-12)
    # the waist (hence the CoM) moves toward the reference ZMP
    p_B, _, _ = modified_poses(s2, np.zeros(3), np.eye(3), P_WS, {s: np.eye(3) for s in SIDES}, ANKLE)
    assert p_B[0] > 0
    np.testing.assert_array_equal(p_B, np.r_[s2.dp, 0.0])


def test_zmp_lateral_error():
    zmp = MID + [0.0, 0.03]  # the ZMP is to the left of the reference: the waist moves right
    new = step(G, zero_state(), inputs(zmp=zmp), DT)
    assert new.dp[1] == pytest.approx(-G.zmp.k * 0.03 * DT, rel=1e-12)


@pytest.mark.parametrize("zmp", [[SOLE_X[0] + 0.01, 0.0],        # 0.01 m inside the back edge
                                 [SOLE_X[1] - 0.005, 0.05],       # 0.005 m inside the front edge
                                 [0.0, SOLE_Y["left"][1] + 0.095 - 0.01],  # near the left edge
                                 [SOLE_X[0] - 0.05, 0.0]])        # outside
def test_zmp_at_the_polygon_edge_does_not_integrate(zmp):
    inp = inputs(zmp=zmp)
    assert support_margin(np.asarray(zmp), inp) <= G.zmp_edge_margin
    new = step(G, zero_state(), inp, DT)
    np.testing.assert_array_equal(new.dp, 0.0)
    state = zero_state()
    state.dp = np.array([0.01, -0.005])
    new = step(G, state, inp, DT)  # only the leak acts
    np.testing.assert_allclose(new.dp, state.dp * (1 - DT / G.zmp.T), rtol=1e-12)


@pytest.mark.parametrize("zmp", [[SOLE_X[1] - 0.005, 0.05], [SOLE_X[0] - 0.05, 0.0]])
def test_tipping_soles_hold_inclination_and_force_difference(zmp):
    """With the ZMP at (or past) the support polygon's edge, laws 1 and 4 only leak."""
    inp = inputs(zmp=zmp, waist_rpy=(0.05, 0.08, 0.0), f={"left": 500.0, "right": 80.0})
    state = zero_state()
    state.phi, state.dz = np.array([0.01, -0.02]), 0.004
    new = step(G, state, inp, DT)
    np.testing.assert_allclose(new.phi, state.phi * (1 - DT / G.inclination.T), rtol=1e-12)
    assert new.dz == pytest.approx(state.dz * (1 - DT / G.force.T), rel=1e-12)
    # the same inputs with the ZMP well inside: both laws act
    settled = step(G, state, inputs(waist_rpy=(0.05, 0.08, 0.0), f={"left": 500.0, "right": 80.0}), DT)
    assert np.all(settled.phi < new.phi)
    assert settled.dz != pytest.approx(new.dz, rel=1e-6)


def test_anti_windup_uses_the_single_support_polygon():
    # between the feet: inside the double-support hull but outside the left sole
    inp = inputs(support=("left",), f={"left": WEIGHT, "right": 0.0}, zmp=MID + [0.0, 0.0], zmp_ref=CENTRE["left"])
    assert support_margin(np.asarray(inp.zmp), inp) < 0
    assert np.all(step(G, zero_state(), inp, DT).dp == 0.0)
    inp.zmp = CENTRE["left"] - [0.03, 0.0]
    assert support_margin(inp.zmp, inp) > G.zmp_edge_margin
    assert step(G, zero_state(), inp, DT).dp[0] > 0


def test_held_zmp_control_neither_integrates_nor_leaks():
    """After a capture step's touchdown (hold_zmp) dp stays where it was, although the
    ZMP is 4 cm behind its reference and well inside the polygon; the filter still runs."""
    state = zero_state()
    state.dp, state.zmp_f = np.array([0.012, -0.007]), MID + [-0.04, 0.0]
    zmp = MID + [-0.04, 0.0]
    assert support_margin(zmp, inputs()) > G.zmp_edge_margin
    inp = inputs(zmp=zmp)
    inp.hold_zmp = True
    held = step(G, state, inp, DT)
    np.testing.assert_array_equal(held.dp, state.dp)
    np.testing.assert_allclose(held.zmp_f, zmp, atol=1e-15)
    free = step(G, state, inputs(zmp=zmp), DT)    # the same tick not held: dp moves forward
    assert free.dp[0] > state.dp[0]


def test_unloaded_zmp_holds_the_filter_and_leaks_dp():
    state = zero_state()
    state.dp = np.array([0.01, 0.02])
    state.zmp_f = np.array([0.03, 0.04])
    new = step(G, state, inputs(zmp=[np.nan, np.nan]), DT)
    np.testing.assert_array_equal(new.zmp_f, state.zmp_f)
    np.testing.assert_allclose(new.dp, state.dp * (1 - DT / G.zmp.T), rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# 3. ankle damping control

def test_double_support_toe_pressure_turns_the_sole_toe_up():
    f = WEIGHT / 2
    cop_l = sole_center("left") + [0.08, 0.0]   # the left sole pressed at its toe
    inp = inputs(cop={"left": cop_l})
    force_d, cop_d = cop_targets(inp, G)
    # the targets keep the total (measured) ZMP: each shifted by half the left's shift
    np.testing.assert_allclose(cop_d["left"], sole_center("left") + [0.04, 0.0], atol=1e-12)
    np.testing.assert_allclose(cop_d["right"], sole_center("right") + [0.04, 0.0], atol=1e-12)
    tau_l = wrench("left", cop_l, f)[:2]
    tau_d_l = np.array([cop_d["left"][1] * f, -cop_d["left"][0] * f])
    assert tau_l[1] < tau_d_l[1]   # tau_y more negative than its target
    new = step(G, zero_state(), inp, DT)
    np.testing.assert_allclose(new.ankle["left"], DT * (tau_l - tau_d_l) / G.foot.D, rtol=1e-9, atol=1e-15)
    assert new.ankle["left"][1] < 0       # toe up
    assert new.ankle["right"][1] > 0      # the other sole, whose CoP is now behind its target: toe down
    assert abs(new.ankle["left"][0]) < 1e-12
    # modified_poses: rotated about the ankle, the toe goes up
    _, _, soles = modified_poses(new, np.zeros(3), np.eye(3), P_WS, {s: np.eye(3) for s in SIDES}, ANKLE)
    p, R = soles["left"]
    assert R[2, 0] > 0   # sole x axis points up
    np.testing.assert_allclose(p + R[:, 2] * ANKLE, P_WS["left"] + [0, 0, ANKLE], atol=1e-15)


def test_dcm_zmp_target_puts_the_zmp_beyond_the_capture_point_and_is_clipped():
    p_ref = np.array([0.1, 0.2])
    xi = p_ref + [0.01, -0.005]
    p_d = dcm_zmp_target(xi, p_ref, 2.0, 0.05)
    np.testing.assert_allclose(p_d, p_ref + 2.0 * (xi - p_ref), atol=1e-15)
    # the linear inverted pendulum's capture point then converges: xi' = omega (xi - p_d) points to p_ref
    assert (xi - p_d) @ (xi - p_ref) < 0
    far = dcm_zmp_target(p_ref + [0.3, 0.4], p_ref, 2.0, 0.05)
    np.testing.assert_allclose(far, p_ref + [0.03, 0.04], atol=1e-15)


def test_the_push_feedback_starts_beyond_its_threshold_and_stops_when_the_stance_or_reference_changes():
    p_ref = np.array([0.0, 0.0])
    dt, on = 0.005, 0.04
    # a capture point 3.6 cm out (Experiment 2's weight shifts at most) does not start it, 4.1 cm does
    assert not dcm_push_active(False, [0.0, 0.036], p_ref, p_ref, True, dt, on)
    assert dcm_push_active(False, [0.0, 0.041], p_ref, p_ref, True, dt, on)
    # once on it stays on, however close the capture point comes back
    assert dcm_push_active(True, [0.0, 0.0005], p_ref, p_ref, True, dt, on)
    # until a foot is no support, or the reference moves faster than REFERENCE_AT_REST
    assert not dcm_push_active(True, [0.0, 0.06], p_ref, p_ref, False, dt, on)
    moved = p_ref + [0.0, 1.1 * REFERENCE_AT_REST * dt]
    assert not dcm_push_active(True, [0.0, 0.06], moved, p_ref, True, dt, on)
    assert dcm_push_active(True, [0.0, 0.06], p_ref + [0.0, 0.9 * REFERENCE_AT_REST * dt], p_ref, True, dt, on)


def test_double_support_cops_add_up_to_the_zmp_target_only_while_both_soles_are_flat():
    target = MID + [0.02, 0.01]
    inp = dataclasses.replace(inputs(), zmp_target=target)
    force_d, cop_d = cop_targets(inp, G)
    total = sum(force_d.values())
    # the target CoPs' common offset puts their force-weighted sum (measured forces, equal here) on the target
    centre_sum = sum(0.5 * (P_WS[s][:2] + cop_d[s]) for s in SIDES)
    np.testing.assert_allclose(centre_sum, target, atol=1e-12)
    assert total == pytest.approx(WEIGHT)
    # the measured ZMP (at MID) is behind the target: both soles turn to press their toes (ankle pitch > 0)
    new = step(G, zero_state(), inp, DT)
    assert new.ankle["left"][1] > 0 and new.ankle["right"][1] > 0
    # a sole below contact_force, or a ZMP at the polygon's edge: the CoPs add up to the measured ZMP again
    light = dataclasses.replace(inputs(f={"left": 10.0, "right": WEIGHT}), zmp_target=target)
    _, cop_light = cop_targets(light, G)
    _, cop_measured = cop_targets(inputs(f={"left": 10.0, "right": WEIGHT}), G)
    np.testing.assert_allclose(cop_light["right"], cop_measured["right"], atol=1e-12)
    _, cop_edge = cop_targets(inp, G, settled=False)
    _, cop_plain = cop_targets(inputs(), G)
    np.testing.assert_allclose(cop_edge["left"], cop_plain["left"], atol=1e-12)


def test_single_support_sole_at_its_toe_edge_turns_toe_up():
    f = WEIGHT
    x = SOLE_X[1] - 0.005   # 5 mm from the toe edge, inside edge_margin
    inp = inputs(support=("left",), f={"left": WEIGHT, "right": 0.0}, cop={"left": [x, 0.0]}, zmp_ref=CENTRE["left"])
    force_d, cop_d = cop_targets(inp, G)
    assert force_d == {"left": pytest.approx(f), "right": 0.0}
    np.testing.assert_allclose(cop_d["left"], [SOLE_X[1] - G.force.edge_margin, 0.0], atol=1e-12)
    new = step(G, zero_state(), inp, DT)
    tau_y, tau_y_d = -x * f, -(SOLE_X[1] - G.force.edge_margin) * f
    assert new.ankle["left"][1] == pytest.approx(DT * (tau_y - tau_y_d) / G.foot.D_single, rel=1e-9)
    assert new.ankle["left"][1] < 0
    assert new.ankle["left"][0] == pytest.approx(0.0, abs=1e-12)


def test_single_support_cop_inside_the_margins_does_not_move_the_ankle():
    inp = inputs(support=("left",), f={"left": WEIGHT, "right": 0.0}, cop={"left": [0.05, -0.03]}, zmp_ref=CENTRE["left"])
    new = step(G, zero_state(), inp, DT)
    np.testing.assert_allclose(new.ankle["left"], 0.0, atol=1e-12)


def test_left_edge_pressure_turns_the_sole_roll_positive():
    # double support: the left sole pressed at its left edge, the right at its centre
    cop_l = np.array([sole_center("left")[0], SOLE_Y["left"][1] - 0.005])
    inp = inputs(cop={"left": cop_l})
    _, cop_d = cop_targets(inp, G)
    f = WEIGHT / 2
    tau_x, tau_x_d = cop_l[1] * f, cop_d["left"][1] * f
    assert tau_x > tau_x_d
    new = step(G, zero_state(), inp, DT)
    assert new.ankle["left"][0] == pytest.approx(DT * (tau_x - tau_x_d) / G.foot.D, rel=1e-9)
    assert new.ankle["left"][0] > 0
    _, _, soles = modified_poses(new, np.zeros(3), np.eye(3), P_WS, {s: np.eye(3) for s in SIDES}, ANKLE)
    assert soles["left"][1][2, 1] > 0   # the sole's y axis (its left edge) goes up
    # single support, the same at the edge
    inp = inputs(support=("right",), f={"left": 0.0, "right": WEIGHT}, cop={"right": [0.0, SOLE_Y["right"][1] - 0.001]},
                 zmp_ref=CENTRE["right"])
    assert step(G, zero_state(), inp, DT).ankle["right"][0] > 0


def test_ankle_rate_is_computed_in_the_sole_frame():
    # a yawed sole pressed at its toe: the torque in W is a mix of x and y, the law is not
    yaw = 0.6
    R = {"left": rz(yaw)}
    inp = inputs(support=("left",), f={"left": WEIGHT, "right": 0.0}, cop={"left": [SOLE_X[1], 0.0]}, R=R,
                 zmp_ref=CENTRE["left"])
    new = step(G, zero_state(), inp, DT)
    expected = DT * (-SOLE_X[1] - (-(SOLE_X[1] - G.force.edge_margin))) * WEIGHT / G.foot.D_single
    assert new.ankle["left"][1] == pytest.approx(expected, rel=1e-9)
    assert new.ankle["left"][0] == pytest.approx(0.0, abs=1e-12)


def test_ankle_leak_and_out_of_contact_return():
    state = zero_state()
    state.ankle = {"left": np.array([0.05, -0.05]), "right": np.array([-0.02, 0.03])}
    # right unloaded: returns with T_free; left in contact at its target: leaks with T_foot
    inp = inputs(support=("left",), f={"left": WEIGHT, "right": 0.0}, cop={"left": [0.0, 0.0]}, zmp_ref=CENTRE["left"])
    new = step(G, state, inp, DT)
    np.testing.assert_allclose(new.ankle["left"], state.ankle["left"] * (1 - DT / G.foot.T), rtol=1e-9)
    np.testing.assert_allclose(new.ankle["right"], state.ankle["right"] * (1 - DT / G.foot.T_free), rtol=1e-12)


def test_free_foot_in_contact_complies_to_zero_torque():
    # a free (non-support) foot touching the ground with its heel: the target torque is zero
    f = 100.0
    cop_r = np.array([-0.08, 0.0])
    inp = inputs(support=("left",), f={"left": WEIGHT - f, "right": f}, cop={"right": cop_r},
                 zmp_ref=CENTRE["left"])
    new = step(G, zero_state(), inp, DT)
    tau = wrench("right", cop_r, f)[:2]
    np.testing.assert_allclose(new.ankle["right"], DT * tau / G.foot.D_single, rtol=1e-12, atol=1e-15)
    assert new.ankle["right"][1] > 0   # heel pressed: toe down, heel up


# ---------------------------------------------------------------------------------------------
# 4. force distribution

@pytest.mark.parametrize("where, alpha", [("left", 0.0), ("right", 1.0), ("mid", 0.5),
                                          ("beyond_left", 0.0), ("beyond_right", 1.0), ("quarter", 0.25)])
def test_force_targets_split_the_weight_by_the_reference_zmp(where, alpha):
    p = {"left": CENTRE["left"], "right": CENTRE["right"], "mid": MID,
         "beyond_left": CENTRE["left"] + [0.05, 0.2], "beyond_right": CENTRE["right"] + [-0.02, -0.3],
         "quarter": 0.75 * CENTRE["left"] + 0.25 * CENTRE["right"] + [0.03, 0.0]}[where]
    f = {"left": 300.0, "right": 200.0}
    force, _ = cop_targets(inputs(zmp_ref=p, f=f), G)
    # each support sole keeps at least min_support_force
    left = float(np.clip((1 - alpha) * 500.0, G.force.min_support_force, 500.0 - G.force.min_support_force))
    assert force["left"] == pytest.approx(left, abs=1e-9)
    assert force["right"] == pytest.approx(500.0 - left, abs=1e-9)
    assert min(force.values()) >= G.force.min_support_force


def test_cop_targets_follow_the_measured_zmp_and_stay_in_the_soles():
    # the measured ZMP 2 cm ahead of the weighted centres: both targets 2 cm ahead of the centres
    inp = inputs(zmp=MID + [0.02, 0.0])
    _, cop = cop_targets(inp, G)
    for s in SIDES:
        np.testing.assert_allclose(cop[s], sole_center(s) + [0.02, 0.0], atol=1e-12)
    # far away: clamped into each sole, edge_margin inside its edges (a rocking sole is laid flat)
    inp = inputs(zmp=MID + [1.0, 1.0])
    _, cop = cop_targets(inp, G)
    for s in SIDES:
        assert cop[s][0] == pytest.approx(SOLE_X[1] - G.force.edge_margin)
        assert cop[s][1] == pytest.approx(SOLE_Y[s][1] - G.force.edge_margin)
    # unloaded or NaN ZMP: the sole centres
    for inp in (inputs(zmp=[np.nan, np.nan]), inputs(f={"left": 5.0, "right": 5.0})):
        _, cop = cop_targets(inp, G)
        for s in SIDES:
            np.testing.assert_allclose(cop[s], sole_center(s), atol=1e-12)


def test_single_support_targets():
    inp = inputs(support=("right",), f={"left": 0.0, "right": WEIGHT}, cop={"right": [0.5, -0.5]},
                 zmp_ref=CENTRE["right"])
    force, cop = cop_targets(inp, G)
    assert force == {"left": 0.0, "right": pytest.approx(WEIGHT)}
    np.testing.assert_array_equal(cop["left"], [0.0, 0.0])
    np.testing.assert_allclose(cop["right"], [SOLE_X[1] - G.force.edge_margin, SOLE_Y["right"][0] + G.force.edge_margin])
    # a support sole that is (still) unloaded: target at its origin
    inp = inputs(support=("right",), f={"left": WEIGHT, "right": 0.0}, zmp_ref=CENTRE["right"])
    np.testing.assert_array_equal(cop_targets(inp, G)[1]["right"], [0.0, 0.0])


def test_reference_zmp_at_the_left_centre_pushes_the_left_sole_down():
    inp = inputs(zmp_ref=CENTRE["left"])   # half the weight on each sole
    force, _ = cop_targets(inp, G)
    assert force["left"] == pytest.approx(WEIGHT - G.force.min_support_force)
    assert force["right"] == pytest.approx(G.force.min_support_force)
    new = step(G, zero_state(), inp, DT)
    assert new.dz == pytest.approx(DT * G.force.k * (WEIGHT - 2 * G.force.min_support_force), rel=1e-12)
    assert new.dz > 0
    _, _, soles = modified_poses(new, np.zeros(3), np.eye(3), P_WS, {s: np.eye(3) for s in SIDES}, ANKLE)
    assert soles["left"][0][2] == pytest.approx(-new.dz / 2, rel=1e-12)
    assert soles["right"][0][2] == pytest.approx(new.dz / 2, rel=1e-12)
    np.testing.assert_allclose(soles["left"][0][:2], P_WS["left"][:2], atol=1e-15)


def test_force_difference_leak_and_single_support_return():
    state = zero_state()
    state.dz = 0.01
    new = step(G, state, inputs(), DT)   # the force difference is at its target
    assert new.dz == pytest.approx(0.01 * (1 - DT / G.force.T), rel=1e-12)
    new = step(G, state, inputs(support=("left",), f={"left": WEIGHT, "right": 0.0}, zmp_ref=CENTRE["left"]), DT)
    assert new.dz == pytest.approx(0.01 * (1 - DT / G.foot.T_free), rel=1e-12)


# ---------------------------------------------------------------------------------------------
# free-foot z yielding

def test_free_foot_touching_the_ground_rises_and_returns_when_unloaded():
    f = 100.0
    assert f > G.contact_force
    inp = inputs(support=("left",), f={"left": WEIGHT - f, "right": f}, zmp_ref=CENTRE["left"])
    new = step(G, zero_state(), inp, DT)
    assert new.z["right"] == pytest.approx(DT * f / G.foot.D_z, rel=1e-12)
    assert new.z["left"] == 0.0
    _, _, soles = modified_poses(new, np.zeros(3), np.eye(3), P_WS, {s: np.eye(3) for s in SIDES}, ANKLE)
    # (the free foot's ankle also complies to its torque: a rotation about the ankle, O(a^2) in z)
    assert soles["right"][0][2] == pytest.approx(new.z["right"], abs=1e-9) and soles["right"][0][2] > 0
    # unloaded: decays with T_free
    state = zero_state()
    state.z["right"] = 0.02
    inp = inputs(support=("left",), f={"left": WEIGHT, "right": 0.0}, zmp_ref=CENTRE["left"])
    new = step(G, state, inp, DT)
    assert new.z["right"] == pytest.approx(0.02 * (1 - DT / G.foot.T_free), rel=1e-12)
    for _ in range(int(5 * G.foot.T_free / DT)):
        new = step(G, new, inp, DT)
    assert 0.0 <= new.z["right"] < 0.02 * np.exp(-4.5)


def test_free_foot_ignores_a_negative_normal_force():
    inp = inputs(support=("left",), f={"left": WEIGHT, "right": -50.0}, zmp_ref=CENTRE["left"])
    assert step(G, zero_state(), inp, DT).z["right"] == 0.0


def test_a_support_foot_does_not_yield_in_z():
    state = zero_state()
    state.z["left"] = 0.01
    new = step(G, state, inputs(), DT)
    assert new.z["left"] == pytest.approx(0.01 * (1 - DT / G.foot.T_free), rel=1e-12)


# ---------------------------------------------------------------------------------------------
# toggles

def _disturbed(support=("left", "right")):
    """Inputs that drive every law: tilted IMU, ZMP off, edge pressure, free foot loaded."""
    f = {"left": WEIGHT / 2, "right": WEIGHT / 2}
    return inputs(support=support, waist_rpy=(0.05, 0.08, 0), waist_rate=(0.2, 0.3, 0), f=f,
                  cop={"left": [0.12, 0.05], "right": [-0.1, -0.05]},
                  zmp=(MID if len(support) == 2 else CENTRE["left"]) + [0.03, 0.02],
                  zmp_ref=CENTRE["left"])


@pytest.mark.parametrize("support", [("left", "right"), ("left",)])
def test_toggles_zero_their_laws_offsets(support):
    inp = _disturbed(support)
    full = step(G, zero_state(), inp, DT)
    assert np.all(full.phi != 0) and np.all(full.dp != 0) and np.any(full.ankle["left"] != 0)
    assert (full.dz != 0) if len(support) == 2 else (full.z["right"] != 0)

    off = step(gains(inclination=InclinationGains(enabled=False)), zero_state(), inp, DT)
    np.testing.assert_array_equal(off.phi, 0.0)
    np.testing.assert_array_equal(off.dp, full.dp)

    off = step(gains(zmp=ZmpGains(enabled=False)), zero_state(), inp, DT)
    np.testing.assert_array_equal(off.dp, 0.0)
    np.testing.assert_array_equal(off.phi, full.phi)

    off = step(gains(foot=FootGains(enabled=False)), zero_state(), inp, DT)
    for s in SIDES:
        np.testing.assert_array_equal(off.ankle[s], 0.0)
        assert off.z[s] == 0.0
    assert off.dz == 0.0
    np.testing.assert_array_equal(off.phi, full.phi)
    np.testing.assert_array_equal(off.dp, full.dp)


@pytest.mark.parametrize("support", [("left", "right"), ("left",)])
def test_a_gain_of_zero_switches_its_term_off(support):
    """inclination.k = d = 0 and zmp.k = 0 leave their laws' offsets where the leaks take
    them (here at zero); force.k = 0 leaves the force difference alone; the other laws
    act as with the full gains."""
    inp = _disturbed(support)
    full = step(G, zero_state(), inp, DT)
    off = step(gains(inclination=dataclasses.replace(G.inclination, k=0.0, d=0.0),
                     zmp=dataclasses.replace(G.zmp, k=0.0), force=dataclasses.replace(G.force, k=0.0)),
               zero_state(), inp, DT)
    np.testing.assert_array_equal(off.phi, 0.0)
    np.testing.assert_array_equal(off.dp, 0.0)
    assert off.dz == 0.0
    for s in SIDES:
        np.testing.assert_array_equal(off.ankle[s], full.ankle[s])
    only_rate = step(gains(inclination=dataclasses.replace(G.inclination, k=0.0)), zero_state(),
                     inputs(waist_rpy=(0.04, 0.0, 0.0), waist_rate=(0.0, 0.5, 0.0)), DT)
    assert only_rate.phi[0] == 0.0 and only_rate.phi[1] == pytest.approx(-G.inclination.d * 0.5 * DT, rel=1e-12)


def test_toggles_off_from_a_nonzero_state():
    state = StabilizerState.from_vector(np.r_[0.1, -0.1, 0.02, -0.02, 0.0, 0.0, 0.1, -0.1, 0.1, -0.1,
                                              0.01, 0.02, 0.02])
    inp = _disturbed()
    assert np.all(step(gains(inclination=InclinationGains(enabled=False)), state, inp, DT).phi == 0)
    assert np.all(step(gains(zmp=ZmpGains(enabled=False)), state, inp, DT).dp == 0)
    # foot off: the offsets are not dropped at once but return to zero with T_free (no jump)
    new = step(gains(foot=FootGains(enabled=False)), state, inp, DT)
    k = 1 - DT / G.foot.T_free
    for s in SIDES:
        np.testing.assert_allclose(new.ankle[s], state.ankle[s] * k, rtol=1e-12)
        assert new.z[s] == pytest.approx(state.z[s] * k, rel=1e-12)
    assert new.dz == pytest.approx(state.dz * k, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# clamps

def assert_within_clamps(state):
    """Every integrator of ``state`` inside its clamp (the gains ``G``)."""
    assert np.all(np.abs(state.phi) <= G.inclination.max_tilt)
    assert np.all(np.abs(state.dp) <= G.zmp.max_offset)
    for s in SIDES:
        assert np.all(np.abs(state.ankle[s]) <= G.foot.max_ankle)
        assert 0.0 <= state.z[s] <= G.foot.max_z
    assert abs(state.dz) <= G.foot.max_z


@pytest.mark.parametrize("support", [("left", "right"), ("left",), ("right",)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_every_clamp_holds_for_huge_inputs(support, sign):
    big = 1e9 * sign
    inp = inputs(support=support, waist_rpy=(big, big, 0), waist_rate=(big, big, 0),
                 zmp_ref=MID + [big, big], zmp=MID if len(support) == 2 else CENTRE[support[0]],
                 f={s: 1e9 for s in SIDES})
    for s in SIDES:
        inp.wrench[s][:3] = [big, -big, big]
    for dt in (DT, 0.1, 1.0):
        state = zero_state()
        for _ in range(200):
            state = step(G, state, inp, dt)
            assert_within_clamps(state)
            assert np.all(np.isfinite(state.to_vector()[[0, 1, 2, 3, 6, 7, 8, 9, 10, 11, 12]]))
        # and they saturate
        assert np.all(np.abs(state.phi) == G.inclination.max_tilt)
        assert np.all(np.abs(state.dp) == G.zmp.max_offset)


def test_clamps_hold_when_the_laws_switch_to_their_return_branches():
    # a saturated state, then the inputs vanish (ZMP invalid, feet unloaded, toggles off)
    state = StabilizerState.from_vector(np.r_[G.inclination.max_tilt, -G.inclination.max_tilt, G.zmp.max_offset, -G.zmp.max_offset,
                                              0.0, 0.0, G.foot.max_ankle, -G.foot.max_ankle,
                                              -G.foot.max_ankle, G.foot.max_ankle,
                                              G.foot.max_z, G.foot.max_z, -G.foot.max_z])
    inp = inputs(f={"left": 0.0, "right": 0.0}, zmp=[np.nan, np.nan])
    for g in (G, gains(foot=FootGains(enabled=False))):
        for dt in (DT, 0.1, G.foot.T_free, 2 * G.foot.T_free, 2 * G.inclination.T):
            assert_within_clamps(step(g, state, inp, dt))


def test_dp_clamp_holds_for_a_huge_time_step_with_the_zmp_unloaded():
    state = zero_state()
    state.dp = np.array([G.zmp.max_offset, 0.0])
    new = step(G, state, inputs(zmp=[np.nan, np.nan]), 3 * G.zmp.T)
    assert np.all(np.abs(new.dp) <= G.zmp.max_offset)


# ---------------------------------------------------------------------------------------------
# geometry helpers

def test_support_margin():
    both = inputs()
    # the double-support hull spans y in [-0.155, 0.155] and x in SOLE_X
    assert support_margin(MID, both) == pytest.approx(SOLE_X[1] - MID[0])
    assert support_margin(np.array([0.0, 0.15]), both) == pytest.approx(0.005)
    assert support_margin(np.array([0.2, 0.0]), both) == pytest.approx(-(0.2 - SOLE_X[1]))
    left = inputs(support=("left",))
    assert support_margin(CENTRE["left"], left) == pytest.approx(0.07)   # half the sole's width
    assert support_margin(MID, left) < 0
    assert support_margin(MID, inputs(support=())) == -np.inf
    # a yawed sole's polygon turns with it
    yaw = np.pi / 2
    inp = inputs(support=("left",), R={"left": rz(yaw)})
    p = P_WS["left"][:2] + rz(yaw)[:2, :2] @ [SOLE_X[1] - 0.01, 0.0]
    assert support_margin(p, inp) == pytest.approx(0.01)


def test_clamp_into_sole():
    R = np.eye(3)
    inside = P_WS["left"][:2] + [0.05, -0.02]
    w, local = clamp_into_sole(inside, "left", P_WS["left"], R)
    np.testing.assert_allclose(w, inside, atol=1e-15)
    np.testing.assert_allclose(local, [0.05, -0.02], atol=1e-15)
    w, local = clamp_into_sole(P_WS["right"][:2] + [1.0, 1.0], "right", P_WS["right"], R)
    np.testing.assert_allclose(local, [SOLE_X[1], SOLE_Y["right"][1]])
    np.testing.assert_allclose(w, P_WS["right"][:2] + local)
    w, local = clamp_into_sole(P_WS["left"][:2] + [-1.0, -1.0], "left", P_WS["left"], R)
    np.testing.assert_allclose(local, [SOLE_X[0], SOLE_Y["left"][0]])
    # yawed sole: the local point is in the sole frame, the world point is its image
    Rz = rz(0.7)
    p = P_WS["left"] + [0.1, 0.2, 0.0]
    w, local = clamp_into_sole(p[:2] + [5.0, 0.0], "left", p, Rz)
    assert SOLE_X[0] <= local[0] <= SOLE_X[1] and SOLE_Y["left"][0] <= local[1] <= SOLE_Y["left"][1]
    np.testing.assert_allclose(w, p[:2] + Rz[:2, :2] @ local, atol=1e-15)
    assert local[0] == pytest.approx(SOLE_X[1])


# ---------------------------------------------------------------------------------------------
# state, gains, poses

def test_state_vector_round_trip():
    x = np.random.default_rng(0).normal(size=StabilizerState.SIZE)
    s = StabilizerState.from_vector(x)
    np.testing.assert_array_equal(s.to_vector(), x)
    assert len(StabilizerState().to_vector()) == StabilizerState.SIZE
    np.testing.assert_array_equal(StabilizerState.from_vector(StabilizerState().to_vector()).to_vector(),
                                  StabilizerState().to_vector())   # NaN filter survives
    # from_vector copies
    x[:] = 0.0
    assert np.all(s.to_vector() != 0.0)
    # the layout of the docstring's order
    np.testing.assert_array_equal(s.phi, s.to_vector()[0:2])
    assert s.z["right"] == s.to_vector()[11] and s.dz == s.to_vector()[12]


def test_default_state_is_at_rest():
    s = StabilizerState()
    assert np.all(s.phi == 0) and np.all(s.dp == 0) and s.dz == 0.0
    assert np.all(np.isnan(s.zmp_f))


def test_gains_validate_accepts_the_defaults():
    StabilizerGains().validate()


_LAW_SECTIONS = ("inclination", "zmp", "foot", "force", "dcm", "joints")


def _numbers(section) -> list[str]:
    return [f.name for f in dataclasses.fields(section) if f.type in (float, "float")]


def test_every_law_is_a_section_with_its_switch_and_every_gain_a_switch_or_a_number():
    """One section per law, each switched by ``enabled``; every other field a switch or a
    number; the capture step's section is checked in tests/test_step_config.py."""
    top = {f.name: f.type for f in dataclasses.fields(StabilizerGains)}
    assert set(_LAW_SECTIONS) | {"step"} <= set(top)
    for name in _LAW_SECTIONS:
        section = getattr(StabilizerGains(), name)
        kinds = {f.name: f.type for f in dataclasses.fields(section)}
        assert kinds["enabled"] in (bool, "bool"), name
        assert all(k in (bool, "bool", float, "float") for k in kinds.values()), name
    assert isinstance(StabilizerGains().step, CaptureStepConfig)


@pytest.mark.parametrize("value", [0.0, -1.0, np.nan, np.inf])
def test_gains_validate_names_the_field_and_that_it_must_be_positive(value):
    """One rule for every number of the laws: positive, or also 0 for a section's
    ``OFF_AT_ZERO`` gains and clamps; the message names its path."""
    for name in _numbers(StabilizerGains):
        with pytest.raises(ValueError, match=rf"^stabilizer\.{name}: .* is not allowed; must be a positive number"):
            gains(**{name: value}).validate()
    for section in _LAW_SECTIONS:
        kind = type(getattr(G, section))
        for name in _numbers(kind):
            bad = gains(**{section: dataclasses.replace(getattr(G, section), **{name: value})})
            if value == 0.0 and name in kind.OFF_AT_ZERO:
                bad.validate()
                continue
            with pytest.raises(ValueError,
                               match=rf"^stabilizer\.{section}\.{name}: .* is not allowed; must be a positive number"):
                bad.validate()


def test_only_gains_and_clamps_whose_zero_means_off_may_be_zero():
    """A leak time constant, a damping that divides or a filter cannot be 0; a gain that
    multiplies an error, or a clamp, can."""
    allowed = {section: set(type(getattr(G, section)).OFF_AT_ZERO) for section in _LAW_SECTIONS}
    assert allowed["inclination"] == {"k", "d", "max_tilt"}
    assert allowed["zmp"] == {"k", "max_offset"}
    assert "D" not in allowed["foot"] and "T" not in allowed["force"] and "filter" not in allowed["zmp"]
    for section, names in allowed.items():
        assert names <= set(_numbers(type(getattr(G, section)))), section


def test_gains_validate_checks_the_step_section_under_its_own_name():
    bad = gains(step=CaptureStepConfig(swing_time=0.0))
    with pytest.raises(ValueError, match=r"^stabilizer\.step\.swing_time: 0\.0 is not allowed"):
        bad.validate()


def test_modified_poses_with_zero_offsets_is_the_reference():
    rng = np.random.default_rng(1)
    for _ in range(20):
        p_WB = rng.normal(size=3)
        R_WB = rz(rng.normal()) @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
        p_WS = {s: rng.normal(size=3) for s in SIDES}
        R_WS = {s: rz(rng.normal()) for s in SIDES}
        state = zero_state()
        state.zmp_f = rng.normal(size=2)   # not an offset
        p_B, R_B, soles = modified_poses(state, p_WB, R_WB, p_WS, R_WS, ANKLE)
        np.testing.assert_array_equal(p_B, p_WB)
        np.testing.assert_array_equal(R_B, R_WB)
        for s in SIDES:
            # the sole is rotated about its ankle: p + R z h - R z h, exact up to one rounding
            np.testing.assert_allclose(soles[s][0], p_WS[s], rtol=0, atol=4e-15)
            np.testing.assert_array_equal(soles[s][1], R_WS[s])


def test_modified_poses_keeps_the_ankle_point_for_any_ankle_offset():
    R_WS = {s: rz(0.3) for s in SIDES}
    state = zero_state()
    state.ankle = {"left": np.array([0.1, -0.15]), "right": np.array([-0.2, 0.05])}
    _, _, soles = modified_poses(state, np.zeros(3), np.eye(3), P_WS, R_WS, ANKLE)
    for s in SIDES:
        p, R = soles[s]
        np.testing.assert_allclose(p + R[:, 2] * ANKLE, P_WS[s] + R_WS[s][:, 2] * ANKLE, atol=1e-15)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
        # roll then pitch in the sole frame
        a0, a1 = state.ankle[s]
        np.testing.assert_allclose(R_WS[s].T @ R, _rx(a0) @ _ry(a1), atol=1e-15)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_the_zmp_filter_is_slower_in_single_support():
    """Single support filters the measured ZMP at zmp_filter, double support at zmp_filter_double."""
    start = zero_state()
    start.zmp_f = MID.copy()
    zmp = MID + [0.01, 0.0]
    single = inputs(support=("left",), f={"left": WEIGHT, "right": 0.0}, zmp=zmp)
    for inp, rate in ((inputs(zmp=zmp), G.zmp.filter_double), (single, G.zmp.filter)):
        new = step(G, start, inp, DT)
        np.testing.assert_allclose(new.zmp_f, MID + (1 - np.exp(-rate * DT)) * (zmp - MID), rtol=1e-12)
    assert G.zmp.filter < G.zmp.filter_double


def test_limit_rate_moves_each_joint_at_most_its_rate_times_the_tick():
    q_prev = np.array([0.0, 1.0, -0.5, 0.2])
    q = np.array([0.5, 0.99, -1.0, 0.2])
    rate = np.array([6.0, 6.0, 3.0, 6.0])         # rad/s
    out = limit_rate(q_prev, q, rate, 0.005)
    np.testing.assert_allclose(out, [0.03, 0.99, -0.515, 0.2])
    np.testing.assert_array_equal(q_prev, [0.0, 1.0, -0.5, 0.2])     # the input is not modified
    # repeated, the command reaches its target at the rate, then stays there
    for _ in range(40):
        out = limit_rate(out, q, rate, 0.005)
    np.testing.assert_allclose(out, q)


def test_limit_joints_keeps_each_command_within_its_position_limits_then_limits_its_rate():
    lower, upper = np.array([-1.2, -0.6, 0.0]), np.array([0.7, 0.35, 2.4])
    rate = np.full(3, 6.0)
    q_prev = np.array([-1.19, 0.0, 0.1])
    out = limit_joints(q_prev, np.array([-1.2034, 0.2, -0.1]), lower, upper, rate, 0.005)
    np.testing.assert_allclose(out, [-1.2, 0.03, 0.07])    # clipped; moving, at most 0.03 rad a tick
    for _ in range(100):
        out = limit_joints(out, np.array([-5.0, 5.0, 5.0]), lower, upper, rate, 0.005)
    np.testing.assert_allclose(out, [-1.2, 0.35, 2.4])


# ---------------------------------------------------------------------------------------------
# the switches beyond the three reflexes

def test_without_force_distribution_each_ankle_complies_toward_zero_torque():
    """``force.enabled`` off (law 4): in double support a sole pressed at its toe
    turns by its whole torque over D (no CoP target), and the force difference control
    does not act even with the reference at the left sole's centre."""
    g = gains(force=ForceGains(enabled=False))
    f = WEIGHT / 2
    cop_l = sole_center("left") + [0.08, 0.0]
    new = step(g, zero_state(), inputs(cop={"left": cop_l}), DT)
    tau_l = wrench("left", cop_l, f)[:2]
    np.testing.assert_allclose(new.ankle["left"], DT * tau_l / g.foot.D, rtol=1e-9, atol=1e-15)
    assert step(g, zero_state(), inputs(zmp_ref=CENTRE["left"]), DT).dz == 0.0
    # single support keeps its target (the measured CoP inside the margins): no change
    single = inputs(support=("left",), f={"left": WEIGHT, "right": 0.0}, zmp_ref=CENTRE["left"])
    np.testing.assert_array_equal(step(g, zero_state(), single, DT).ankle["left"],
                                  step(G, zero_state(), single, DT).ankle["left"])


@pytest.mark.parametrize("zmp", [[SOLE_X[1] - 0.005, 0.05], [0.0, SOLE_Y["left"][1] + 0.095 - 0.01]])
def test_without_the_edge_freeze_laws_1_and_2_integrate_at_the_polygon_edge(zmp):
    inp = inputs(zmp=zmp, waist_rpy=(0.05, 0.08, 0.0))
    frozen = step(G, zero_state(), inp, DT)
    np.testing.assert_array_equal(frozen.phi, 0.0)
    np.testing.assert_array_equal(frozen.dp, 0.0)
    free = step(gains(edge_freeze=False), zero_state(), inp, DT)
    assert np.all(free.phi < 0.0), "the waist is turned back against its tilt"
    assert np.all(free.dp != 0.0)


@pytest.mark.parametrize("support", [("left", "right"), ("left",), ("right",)])
def test_support_margin_is_the_signed_distance_inside_the_support_soles_hull(support):
    """The per-tick margin (plain floats) against the polygon path: the hull of the support
    soles' corners in W (soles yawed 0.3 and -0.2 rad) and its edge distance, at points
    inside, outside and beyond either sole; -inf with no support sole."""
    yaw = {"left": 0.3, "right": -0.2}
    R = {s: np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
         for s, a in yaw.items()}
    inp = inputs(support=support, R=R)
    hull = convex_hull(np.vstack([sole_polygon(s, inp.p_WS[s], R[s]) for s in support]))
    for p in ([0.0, 0.0], [0.02, 0.09], [0.3, 0.0], [0.0, -0.3], [-0.1, 0.12], [0.05, -0.1]):
        assert support_margin(np.array(p), inp) == pytest.approx(distance_inside_polygon(np.array(p), hull),
                                                                  abs=1e-12)
    none = dataclasses.replace(inp, support={s: False for s in SIDES})
    assert support_margin(np.zeros(2), none) == -np.inf
