"""Tests of systems/motion/rmc.py: Resolved Momentum Control on the reference model (no diagram)."""

from types import SimpleNamespace

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.scenario import MOMENTUM_COMPONENTS as SCENARIO_COMPONENTS, RmcConfig, Scenario
from diagrams.humanoid_diagram import initial_positions
from systems.humanoid_model import HALF_SITTING, JOINT_NAMES, add_humanoid, joint_vector
from systems.operator.joystick import TARGETS, twist_slice
from systems.motion.rmc import (HELD_JOINTS, LIMB_NAMES, LIMBS, MOMENTUM_COMPONENTS, MOMENTUM_ROW, ResolvedMomentumControl,
                         quaternion_step, selection_rows, zmp_from_momentum)
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix

DT = 0.005


@pytest.fixture(scope="module")
def rmc(plant):
    return ResolvedMomentumControl.from_config(plant, RmcConfig())


@pytest.fixture(scope="module")
def paper(plant):
    """The paper's method alone: no joint-limit scaling of the twists (only the clamp)."""
    return ResolvedMomentumControl.from_config(plant, RmcConfig(), limit_joints=False)


@pytest.fixture(scope="module")
def q_stand(plant):
    return initial_positions(plant, Scenario())


def random_q(plant, rng, joint_noise=0.1, rmc=None):
    """Near half-sitting: perturbed joints, random base attitude (any yaw) and position.

    With ``rmc``, draws again until no limb is within its damping zone.
    """
    while True:
        q = _random_q(plant, rng, joint_noise)
        if rmc is None or np.all(rmc.solve(q, np.zeros(36), q[4:7], True, True).damping_sq == 0):
            return q


def _random_q(plant, rng, joint_noise):
    q = np.zeros(plant.num_positions())
    rpy = RollPitchYaw(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-np.pi, np.pi))
    q[:4] = RotationMatrix(rpy).ToQuaternion().wxyz()
    q[4:7] = rng.uniform([-1, -1, 0.6], [1, 1, 0.8])
    joints = joint_vector(HALF_SITTING) + rng.normal(0.0, joint_noise, len(JOINT_NAMES))
    q[7:] = np.clip(joints, plant.GetPositionLowerLimits()[7:] + 0.05, plant.GetPositionUpperLimits()[7:] - 0.05)
    return q


def random_twists(rng, scale=0.2):
    return rng.uniform(-scale, scale, 36)


def jacobians(plant, q):
    """Independent Drake Jacobians (6 x nv) of every end effector at q."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    W = plant.world_frame()
    out = {}
    for limb in LIMBS:
        frame = plant.GetFrameByName(limb.frame)
        out[limb.name] = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, np.zeros(3), W, W)
    return out


def skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


# ---------------------------------------------------------------- the CMM

def test_centroidal_momentum_matrix_matches_drake(plant, rmc):
    rng = np.random.default_rng(1)
    ctx = plant.CreateDefaultContext()
    for _ in range(10):
        q = random_q(plant, rng, joint_noise=0.5)
        v = rng.normal(0, 1, plant.num_velocities())
        A_G, p_G, m = rmc.centroidal_momentum_matrix(q)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        p_WG = plant.CalcCenterOfMassPositionInWorld(ctx)
        np.testing.assert_allclose(p_G, p_WG, atol=1e-12)
        assert m == pytest.approx(plant.CalcTotalMass(ctx), rel=1e-12)
        h = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, p_WG)
        np.testing.assert_allclose(A_G @ v, np.r_[h.rotational(), h.translational()], atol=1e-9)


def test_base_columns_are_the_rigid_shift(plant, q_stand):
    """X_i of eq. (2): the base columns of each end effector's Jacobian."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q_stand)
    for name, J in jacobians(plant, q_stand).items():
        limb = next(l for l in LIMBS if l.name == name)
        frame = plant.GetFrameByName(limb.frame)
        r = frame.CalcPoseInWorld(ctx).translation() - q_stand[4:7]
        X = np.block([[np.eye(3), np.zeros((3, 3))], [-skew(r), np.eye(3)]])
        np.testing.assert_allclose(J[:, :6], X, atol=1e-12)


# ---------------------------------------------------------------- eq. (3) and (2)

@pytest.mark.parametrize("supports", [(True, True), (True, False), (False, True)])
def test_selected_momentum_and_twists_reproduced(plant, paper, supports):
    rng = np.random.default_rng(hash(supports) % 1000)
    left, right = supports
    for _ in range(8):
        q = random_q(plant, rng, rmc=paper)
        twists = random_twists(rng)
        r_ref = rng.normal(0, 0.05, 3) + q[4:7]
        sol = paper.solve(q, twists, r_ref, left, right)
        assert np.all(sol.damping_sq == 0.0), "test configurations must be away from singularities"
        # Eq. (5) and the selection.
        _, p_G, m = paper.centroidal_momentum_matrix(q)
        np.testing.assert_allclose(sol.h_ref[3:], m * 10.0 * (r_ref - p_G), atol=1e-12)
        np.testing.assert_allclose(sol.h_ref[:3], 0.0)
        rows = [MOMENTUM_ROW[s] for s in ("Px", "Py", "Pz", "Lz")]
        np.testing.assert_allclose(sol.h[rows], sol.h_ref[rows], atol=1e-9)
        # The achieved momentum is A_G v (CMM checked above against Drake).
        J = jacobians(plant, q)
        v = sol.v
        for limb, target, support in (("right_leg", "right_foot", right), ("left_leg", "left_foot", left)):
            V = J[limb] @ v
            if support:
                np.testing.assert_allclose(V, 0.0, atol=1e-9)
            else:
                np.testing.assert_allclose(V, twists[twist_slice(target)], atol=1e-9)
        for limb, target in (("right_arm", "right_hand"), ("left_arm", "left_hand")):
            np.testing.assert_allclose(J[limb] @ v, twists[twist_slice(target)], atol=1e-9)
        # Head: 2 DOF, the angular velocity along the two neck axes follows the command.
        J_neck = J["head"][:3, [6 + JOINT_NAMES.index("neck_yaw"), 6 + JOINT_NAMES.index("neck_pitch")]]
        w_head = J["head"][:3] @ v
        np.testing.assert_allclose(J_neck.T @ (w_head - twists[twist_slice("head")][:3]), 0.0, atol=1e-9)
        # Held joints do not move.
        for name in ("chest_yaw", "chest_pitch", "r_gripper", "l_gripper"):
            assert v[6 + JOINT_NAMES.index(name)] == 0.0


@pytest.mark.parametrize("weight", [1.0, 10.0])
def test_eq3_against_independent_pseudo_inverse(plant, weight):
    """V_B equals A# S (h_ref - sum A_i J_i^-1 V_i_ref) + (E - A# S A_bar) V_B_ref, with A# the
    generalized inverse of S A_bar weighted by W = diag(w E3, E3) (w = 1: the printed pseudo-inverse)."""
    rmc = ResolvedMomentumControl(plant, rotation_weight=weight, limit_joints=False)
    rng = np.random.default_rng(7)
    q = random_q(plant, rng, rmc=rmc)
    twists = random_twists(rng)
    sol = rmc.solve(q, twists, q[4:7] + [0.02, -0.01, -0.1], False, True)
    A_G = sol.A_G
    J = jacobians(plant, q)
    A_bar, c = A_G[:, :6].copy(), np.zeros(6)
    for limb in LIMBS:
        cols = [6 + JOINT_NAMES.index(n) for n in limb.joints]
        rows = slice(0, 3) if limb.angular_only else slice(0, 6)
        Ji, Xi = J[limb.name][rows][:, cols], J[limb.name][rows, :6]
        Jinv = np.linalg.pinv(Ji)
        V = sol.V_ref[limb.name]
        A_bar -= A_G[:, cols] @ Jinv @ Xi
        c += A_G[:, cols] @ Jinv @ V
    S = np.eye(6)[[MOMENTUM_ROW[s] for s in ("Px", "Py", "Pz", "Lz")]]
    W_half_inv = np.diag(np.r_[np.full(3, weight ** -0.5), np.ones(3)])
    SA_pinv = W_half_inv @ np.linalg.pinv(S @ A_bar @ W_half_inv)
    V_B_ref = twists[twist_slice("torso")]
    V_B = SA_pinv @ S @ (sol.h_ref - c) + (np.eye(6) - SA_pinv @ S @ A_bar) @ V_B_ref
    np.testing.assert_allclose(sol.V_B, V_B, atol=1e-9)
    assert np.array_equal(sol.V_ref["right_leg"], np.zeros(6))  # right foot is support


def test_unselected_components_are_free(plant, rmc, q_stand):
    """Default S leaves Lx, Ly free: a foot command changes them; selecting all six pins them."""
    twists = np.zeros(36)
    twists[twist_slice("right_foot")] = [0, 0, 0, 0.1, 0, 0.05]
    r_ref = rmc.centroidal_momentum_matrix(q_stand)[1]
    sol = rmc.solve(q_stand, twists, r_ref, True, False)
    assert np.linalg.norm(sol.h[:2] - sol.h_ref[:2]) > 1e-3
    full = ResolvedMomentumControl(rmc.plant, selection=list(MOMENTUM_COMPONENTS))
    sol6 = full.solve(q_stand, twists, r_ref, True, False)
    np.testing.assert_allclose(sol6.h, sol6.h_ref, atol=1e-9)


def test_null_space_torso_yaw_command(plant, q_stand):
    twists = np.zeros(36)
    twists[twist_slice("torso")] = [0, 0, 0.3, 0, 0, 0]
    p_only = ResolvedMomentumControl(plant, selection=["Px", "Py", "Pz"])
    r_ref = p_only.centroidal_momentum_matrix(q_stand)[1]
    sol = p_only.solve(q_stand, twists, r_ref, True, False)
    np.testing.assert_allclose(sol.h[3:], 0.0, atol=1e-9)
    assert sol.V_B[2] > 0.2, sol.V_B  # the yaw rate appears in the base twist
    # Without the torso command there is no yaw; with Lz selected (Lz_ref = 0) it is suppressed.
    assert abs(p_only.solve(q_stand, np.zeros(36), r_ref, True, False).V_B[2]) < 1e-9
    default = ResolvedMomentumControl(plant)
    assert abs(default.solve(q_stand, twists, r_ref, True, False).V_B[2]) < 0.5 * sol.V_B[2]


def test_no_command_at_reference_is_at_rest(rmc, q_stand):
    r = rmc.centroidal_momentum_matrix(q_stand)[1]
    sol = rmc.solve(q_stand, np.zeros(36), r, True, True)
    np.testing.assert_allclose(sol.v, 0.0, atol=1e-12)


# ---------------------------------------------------------------- singularities, limits

def _stretched_right_leg(q_stand, knee):
    q = q_stand.copy()
    for j in ("r_hip_pitch", "r_hip_roll", "r_hip_yaw", "r_ankle_pitch", "r_ankle_roll"):
        q[7 + JOINT_NAMES.index(j)] = 0.0
    q[7 + JOINT_NAMES.index("r_knee")] = knee
    return q


@pytest.mark.parametrize("knee", [0.0, 1e-4, 1e-3, 0.01])
def test_stretched_knee_is_bounded(rmc, q_stand, knee):
    q = _stretched_right_leg(q_stand, knee)
    twists = np.zeros(36)
    twists[twist_slice("right_foot")] = [0, 0, 0, 0, 0, -0.05]   # away from the hip
    sol = rmc.solve(q, twists, rmc.centroidal_momentum_matrix(q)[1], True, False)
    assert sol.damping_sq[0] > 0.0 and sol.sigma_min[0] < rmc.singular_threshold
    assert np.all(np.isfinite(sol.v))
    assert np.max(np.abs(sol.theta_dot["right_leg"])) < 5.0       # rad/s
    rows = [MOMENTUM_ROW[s] for s in rmc.selection]
    np.testing.assert_allclose(sol.h[rows], sol.h_ref[rows], atol=1e-9)  # still exact


@pytest.mark.parametrize("knee", [0.0, 1e-4, 1e-3, 0.01])
def test_damped_inverse_of_stretched_leg_is_bounded(plant, rmc, q_stand, knee):
    """||J^#|| <= 1 / (2 d sqrt(1 - d^2/eps^2)) for the damped inverse; the exact one explodes."""
    q = _stretched_right_leg(q_stand, knee)
    cols = [6 + JOINT_NAMES.index(n) for n in LIMBS[0].joints]
    J = jacobians(plant, q)["right_leg"][:, cols]
    Jinv, s_min, lam2 = rmc.damped_inverse(J[None])
    d, eps = rmc.damping, rmc.singular_threshold
    assert np.linalg.norm(Jinv[0], 2) <= 1.0 / (2 * d * np.sqrt(1 - d * d / eps ** 2)) + 1e-9
    if knee > 0:
        assert np.linalg.norm(np.linalg.inv(J), 2) > 10 * np.linalg.norm(Jinv[0], 2)


def test_damped_inverse_is_exact_away_from_singularities(rmc):
    rng = np.random.default_rng(3)
    J = rng.normal(0, 1, (2, 6, 6)) + 3 * np.eye(6)
    Jinv, s_min, lam2 = rmc.damped_inverse(J)
    assert np.all(s_min > rmc.singular_threshold) and np.all(lam2 == 0)
    np.testing.assert_allclose(Jinv, np.linalg.inv(J), atol=1e-12)
    # Fast path == SVD path, damped or not.
    J_sing = J.copy()
    J_sing[1, :, 0] = J_sing[1, :, 1] * (1 + 1e-6)
    for stack in (J, J_sing):
        a, b = rmc._damped_inverse_fast(stack), rmc.damped_inverse(stack)
        np.testing.assert_allclose(a[0], b[0], atol=1e-8)
        np.testing.assert_allclose(a[2], b[2], atol=1e-12)


def test_joint_limit_clamp(rmc, q_stand):
    twists = np.zeros(36)
    twists[twist_slice("right_hand")] = [0.5, -0.3, 0.2, 0.3, 0.2, -0.2]
    r = rmc.centroidal_momentum_matrix(q_stand)[1]
    sol = rmc.solve(q_stand, twists, r, True, True)
    rates = sol.v[6:]
    room = np.where(rates > 0, rmc.q_upper - q_stand[7:], rmc.q_lower - q_stand[7:])
    with np.errstate(divide="ignore"):
        time_to_limit = np.where(rates != 0, room / rates, np.inf)
    j = int(np.argmin(time_to_limit))
    dt = 1.5 * time_to_limit[j]                  # a step long enough to cross joint j's limit
    assert dt < 1.0
    limit = rmc.q_upper[j] if rates[j] > 0 else rmc.q_lower[j]
    q_next, sol = rmc.step(q_stand, twists, r, True, True, dt)
    assert q_next[7 + j] == limit
    assert sol.at_limit[j] and JOINT_NAMES[j] in sol.clamped_joints
    assert sol.at_limit.sum() == 1
    assert np.all(q_next[7:] <= rmc.q_upper) and np.all(q_next[7:] >= rmc.q_lower)
    np.testing.assert_allclose(sol.v_realized[6 + j], rates[j] / 1.5, rtol=1e-9)
    # The solved momentum meets the reference; the clamped step does not.
    rows = [MOMENTUM_ROW[s] for s in rmc.selection]
    np.testing.assert_allclose(sol.h[rows], sol.h_ref[rows], atol=1e-9)
    assert np.max(np.abs(sol.h_realized[rows] - sol.h_ref[rows])) > 1e-6
    # No clamp: nothing reported, realized == solved.
    q_next2, sol2 = rmc.step(q_stand, twists, r, True, True, DT)
    assert not sol2.at_limit.any() and sol2.clamped_joints == ()
    np.testing.assert_array_equal(sol2.v_realized, sol2.v)


def test_integration_step(rmc, q_stand):
    rng = np.random.default_rng(11)
    v = rng.normal(0, 0.5, 36)
    q_next, at_limit = rmc.integrate(q_stand, v, DT)
    np.testing.assert_allclose(q_next[4:7], q_stand[4:7] + DT * v[3:6], atol=1e-15)
    np.testing.assert_allclose(q_next[7:], np.clip(q_stand[7:] + DT * v[6:], rmc.q_lower, rmc.q_upper))
    R0 = RotationMatrix(Quaternion(q_stand[:4]))
    R1 = RotationMatrix(Quaternion(q_next[:4]))
    w = v[:3]
    angle = np.linalg.norm(w) * DT
    from pydrake.common.eigen_geometry import AngleAxis
    R_expected = RotationMatrix(AngleAxis(angle, w / np.linalg.norm(w))).multiply(R0)
    np.testing.assert_allclose(R1.matrix(), R_expected.matrix(), atol=1e-12)
    assert np.linalg.norm(q_next[:4]) == pytest.approx(1.0, abs=1e-14)
    # Quaternion step: w in world axes; small-angle limit.
    np.testing.assert_allclose(quaternion_step(np.array([1.0, 0, 0, 0]), np.zeros(3), DT), [1, 0, 0, 0])


# ---------------------------------------------------------------- validation, helpers

def test_bad_selection_is_value_error_naming_selection(plant):
    for bad in (["Px", "Qz"], [], ["Px", "Px"], "Px"):
        with pytest.raises(ValueError, match="selection"):
            ResolvedMomentumControl(plant, selection=bad)
    with pytest.raises(ValueError, match="selection.*Px"):
        selection_rows(["Lw"])


def test_bad_inputs_are_value_errors(plant, rmc, q_stand):
    with pytest.raises(ValueError, match="twists36"):
        rmc.solve(q_stand, np.zeros(30), np.zeros(3), True, True)
    with pytest.raises(ValueError, match="r_ref"):
        rmc.solve(q_stand, np.zeros(36), np.zeros(2), True, True)
    with pytest.raises(ValueError, match="q"):
        rmc.solve(q_stand[:30], np.zeros(36), np.zeros(3), True, True)
    with pytest.raises(ValueError, match="r_ref"):
        rmc.solve(q_stand, np.zeros(36), [np.nan, 0, 0], True, True)
    with pytest.raises(ValueError, match="L_ref"):
        ResolvedMomentumControl(plant, L_ref=[0, 0])
    with pytest.raises(ValueError, match="k"):
        ResolvedMomentumControl(plant, k=-1.0)
    with pytest.raises(ValueError, match="damping"):
        ResolvedMomentumControl(plant, damping=-0.1)
    with pytest.raises(ValueError, match="dt"):
        rmc.step(q_stand, np.zeros(36), np.zeros(3), True, True, 0.0)
    discrete = MultibodyPlant(0.001)
    add_humanoid(discrete)
    discrete.Finalize()
    with pytest.raises(ValueError, match="plant"):
        ResolvedMomentumControl(discrete)


def test_momentum_components_match_scenario():
    assert set(MOMENTUM_COMPONENTS) == set(SCENARIO_COMPONENTS)


def test_zmp_from_momentum():
    com = np.array([0.1, -0.05, 0.8])
    np.testing.assert_allclose(zmp_from_momentum(com, np.zeros(3), 58.0), com[:2])
    P_dot = np.array([5.8, -11.6, 0.0])          # c_ddot = (0.1, -0.2, 0) m/s^2
    np.testing.assert_allclose(zmp_from_momentum(com, P_dot, 58.0, g=10.0),
                               com[:2] - 0.8 * np.array([0.1, -0.2]) / 10.0)


# ---------------------------------------------------------------- joint limits (twist scaling)

HELD = [JOINT_NAMES.index(n) for n in HELD_JOINTS]


def _hand_away_from_shoulder(plant, q, side="r"):
    """Unit vector (W) from the shoulder to the hand: the direction that stretches the arm."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    p_hand = plant.GetFrameByName(f"{side}_hand").CalcPoseInWorld(ctx).translation()
    p_shoulder = plant.GetBodyByName(f"{side}_shoulder_pitch_link").EvalPoseInWorld(ctx).translation()
    d = p_hand - p_shoulder
    return d / np.linalg.norm(d)


def _drive(rmc, q, twists, r_ref, steps, supports=(True, True)):
    """``steps`` integrated ticks of DT from q: the list of (q at the tick, its solution), and the final q."""
    out = []
    for _ in range(steps):
        q_next, sol = rmc.step(q, twists, r_ref, *supports, DT)
        out.append((q, sol))
        q = q_next
    return out, q


def _check_walls_and_momentum(rmc, run, twists, r_ref, supports=(True, True)):
    """Every tick: no clamp, every joint inside its limits less the margin, eq. (3), and every
    joint rate inside its window (the momentum term alone stays inside in these runs)."""
    lo_wall, hi_wall = rmc.q_lower + rmc.joint_margin, rmc.q_upper - rmc.joint_margin
    for q, sol in run:
        assert not sol.at_limit.any(), sol.clamped_joints
        assert np.all(q[7:] >= lo_wall - 1e-9) and np.all(q[7:] <= hi_wall + 1e-9), \
            [JOINT_NAMES[j] for j in np.flatnonzero((q[7:] < lo_wall - 1e-9) | (q[7:] > hi_wall + 1e-9))]
        rows = sol.selected_rows
        np.testing.assert_allclose(sol.h[rows], sol.h_ref[rows], atol=1e-9)
        np.testing.assert_array_equal(sol.h_realized, sol.h)
        v0 = rmc.target_contributions(q, twists, r_ref, *supports)[1][6:]
        assert np.all(v0 <= sol.rate_upper + 1e-9) and np.all(v0 >= sol.rate_lower - 1e-9)
        assert np.all(sol.v[6:] <= sol.rate_upper + 1e-9) and np.all(sol.v[6:] >= sol.rate_lower - 1e-9)


def _check_hand_eq2(plant, rmc, run, command, limb="right_arm", target="right_hand"):
    """Eq. (2) for the scaled twist alpha * command, in its damped form J^# (alpha V - X V_B) for
    the arm's joints, and as the realized hand twist J v = alpha V wherever the arm is undamped.
    Returns the number of ticks that were scaled (0 < alpha < 1) and undamped."""
    limb_i = LIMB_NAMES.index(limb)
    cols = [6 + JOINT_NAMES.index(n) for n in LIMBS[limb_i].joints]
    exact = 0
    for q, sol in run:
        alpha = sol.twist_scale[target]
        assert 0.0 <= alpha <= 1.0
        np.testing.assert_allclose(sol.V_ref[limb], alpha * command, atol=1e-15)
        J = jacobians(plant, q)[limb]
        Jinv = rmc.damped_inverse(J[None, :, cols])[0][0]
        np.testing.assert_allclose(sol.v[cols], Jinv @ (alpha * command - J[:, :6] @ sol.V_B), atol=1e-9)
        if sol.damping_sq[limb_i] == 0.0:
            np.testing.assert_allclose(J @ sol.v, alpha * command, atol=1e-9)
            exact += 0.0 < alpha < 1.0
    return exact


def _check_smooth_wall(rmc, run, joint):
    """The joint's rate changes per tick by at most (vmax dt / band) times its previous rate: the
    virtual wall's decay, never the clamp's drop to zero."""
    j = JOINT_NAMES.index(joint)
    rate = np.array([sol.v[6 + j] for _, sol in run])
    factor = rmc.vmax[j] * DT / rmc.joint_band          # 0.2 with the defaults
    assert np.all(np.abs(np.diff(rate)) <= factor * np.abs(rate[:-1]) + 1e-9), np.abs(np.diff(rate)).max()
    return rate


def test_the_solve_is_the_momentum_term_plus_one_part_per_target(plant, paper):
    """v = v_0 + sum_t v_t (to 1e-9), v_0 the solve without commands; each part keeps the
    selected momentum (S A_G v_t = 0); with hands held in W the parts are the single-target solves."""
    rng = np.random.default_rng(21)
    for idle_hands in ("hold", "ride"):
        rmc = ResolvedMomentumControl.from_config(plant, RmcConfig(), idle_hands=idle_hands)
        plain = ResolvedMomentumControl.from_config(plant, RmcConfig(), idle_hands=idle_hands, limit_joints=False)
        for k in range(12):
            q = random_q(plant, rng, rmc=paper)
            twists = random_twists(rng)
            if k % 3 == 0:
                twists[twist_slice("left_hand")] = 0.0          # an idle hand (held or riding)
            r_ref = rmc.centroidal_momentum_matrix(q)[1] + rng.normal(0, 0.02, 3)
            supports = (bool(k % 2), bool(k % 4 < 2))
            v, v0, parts = rmc.target_contributions(q, twists, r_ref, *supports)
            np.testing.assert_array_equal(v, plain.solve(q, twists, r_ref, *supports).v)
            np.testing.assert_allclose(v0 + sum(parts.values()), v, atol=1e-9)
            sol0 = plain.solve(q, np.zeros(36), r_ref, *supports)
            rows = sol0.selected_rows
            np.testing.assert_allclose((sol0.A_G @ v0)[rows], sol0.h_ref[rows], atol=1e-9)
            for t, part in parts.items():
                np.testing.assert_allclose((sol0.A_G @ part)[rows], 0.0, atol=1e-9)
            if idle_hands == "hold":
                np.testing.assert_allclose(v0, sol0.v, atol=1e-9)
                for t, part in parts.items():
                    only_t = np.zeros(36)
                    only_t[twist_slice(t)] = twists[twist_slice(t)]
                    np.testing.assert_allclose(part, plain.solve(q, only_t, r_ref, *supports).v - v0, atol=1e-9)


def test_rate_window_is_a_virtual_wall(plant, rmc, q_stand):
    """Full speed until ``band`` before the wall (limit less margin), then proportional to the
    distance left, zero at and beyond the wall, where moving back inward stays allowed."""
    vmax, m, band = rmc.vmax, rmc.joint_margin, rmc.joint_band
    np.testing.assert_allclose(vmax, 6.0 * np.ones(30))      # the model's velocity limits
    j = JOINT_NAMES.index("r_elbow")
    q = q_stand.copy()
    for distance, expected in ((0.3, 1.0), (band, 1.0), (0.5 * band, 0.5), (0.1 * band, 0.1), (0.0, 0.0),
                               (-0.02, 0.0), (-m - 0.1, 0.0)):   # the last one beyond the joint's limit
        q[7 + j] = rmc.q_upper[j] - m - distance
        lo, hi = rmc.rate_window(q)
        assert hi[j] == pytest.approx(expected * vmax[j], abs=1e-12)
        assert lo[j] == -vmax[j]                            # the lower wall is far: inward at full speed
    rng = np.random.default_rng(4)
    for _ in range(50):
        q[7:] = rng.uniform(rmc.q_lower - 0.2, rmc.q_upper + 0.2)
        lo, hi = rmc.rate_window(q)
        assert np.all(lo <= 0.0) and np.all(hi >= 0.0) and np.all(hi <= vmax) and np.all(lo >= -vmax)
    half = ResolvedMomentumControl.from_config(plant, RmcConfig(), joint_speed_fraction=0.5)
    np.testing.assert_allclose(half.rate_window(q_stand)[1], np.minimum(
        3.0, 3.0 * np.clip((rmc.q_upper - m - q_stand[7:]) / band, 0, 1)))


def test_arm_stretch_stops_at_the_elbow_wall(plant, rmc, paper, q_stand):
    """The right hand driven at 0.2 m/s away from the shoulder (toward full stretch): the elbow
    (upper limit 0 rad, stretched) stops at the wall 0.05 rad before it, smoothly, with alpha -> 0;
    eq. (2) holds for the scaled twist and eq. (3) every tick; the clamp never fires."""
    command = np.r_[0.0, 0.0, 0.0, 0.2 * _hand_away_from_shoulder(plant, q_stand)]
    twists = np.zeros(36)
    twists[twist_slice("right_hand")] = command
    r_ref = rmc.centroidal_momentum_matrix(q_stand)[1]
    run, q_end = _drive(rmc, q_stand, twists, r_ref, 400)
    _check_walls_and_momentum(rmc, run, twists, r_ref)
    assert _check_hand_eq2(plant, rmc, run, command) >= 2        # scaled and exact before the damping zone
    rate = _check_smooth_wall(rmc, run, "r_elbow")
    assert rate.max() == pytest.approx(rmc.vmax[JOINT_NAMES.index("r_elbow")])   # the velocity limit held it
    sols = [sol for _, sol in run]
    assert sols[0].twist_scale["right_hand"] == 1.0 and sols[0].limiting_joint["right_hand"] == ""
    scaled = [s for s in sols if s.twist_scale["right_hand"] < 1.0]
    assert scaled and all(s.limiting_joint["right_hand"] == "r_elbow" for s in scaled)
    alphas = [s.twist_scale["right_hand"] for s in scaled]
    assert all(a1 <= a0 + 1e-12 for a0, a1 in zip(alphas, alphas[1:]))    # monotone toward 0
    assert alphas[-1] < 1e-6
    j = JOINT_NAMES.index("r_elbow")
    assert q_end[7 + j] == pytest.approx(rmc.q_upper[j] - rmc.joint_margin, abs=1e-6)
    # Nothing else was scaled (the other targets have no command), the other joints did not move much.
    assert all(s.twist_scale[t] == 1.0 for s in sols for t in TARGETS if t != "right_hand")
    # The paper's method alone runs the elbow into its limit: the clamp fires and breaks eq. (3).
    run_paper, _ = _drive(paper, q_stand, twists, r_ref, 40)
    clamped = [sol for _, sol in run_paper if sol.at_limit.any()]
    assert clamped and "r_elbow" in clamped[0].clamped_joints
    assert max(np.abs(s.h_realized - s.h).max() for s in clamped) > 1e-4


def test_hand_toward_the_shoulder_stops_at_the_shoulder_wall_exactly(plant, q_stand):
    """The right hand driven at 0.2 m/s toward the shoulder (the other hand held in W):
    r_shoulder_pitch reaches its wall (1.0 - 0.05 rad) away from any singularity, so eq. (2)
    holds exactly, J v = alpha V, every tick."""
    rmc = ResolvedMomentumControl.from_config(plant, RmcConfig(), idle_hands="hold")
    command = np.r_[0.0, 0.0, 0.0, -0.2 * _hand_away_from_shoulder(plant, q_stand)]
    twists = np.zeros(36)
    twists[twist_slice("right_hand")] = command
    r_ref = rmc.centroidal_momentum_matrix(q_stand)[1]
    run, q_end = _drive(rmc, q_stand, twists, r_ref, 500)
    _check_walls_and_momentum(rmc, run, twists, r_ref)
    assert all(sol.damping_sq[2] == 0.0 for _, sol in run)
    assert _check_hand_eq2(plant, rmc, run, command) > 10
    _check_smooth_wall(rmc, run, "r_shoulder_pitch")
    last = run[-1][1]
    assert last.twist_scale["right_hand"] < 1e-6 and last.limiting_joint["right_hand"] == "r_shoulder_pitch"
    j = JOINT_NAMES.index("r_shoulder_pitch")
    assert q_end[7 + j] == pytest.approx(rmc.q_upper[j] - rmc.joint_margin, abs=1e-6)


@pytest.mark.parametrize("w", [[0.0, 0.0, 0.5], [0.3, 0.0, 0.0]], ids=["yaw", "roll"])
def test_a_held_torso_rotation_stops_with_the_legs_inside_their_margins(plant, q_stand, w):
    """A torso rotation (rad/s) held for 4 s, both feet down, hands riding: the waist turns until a
    leg joint reaches its wall, then stops (alpha_torso -> 0); the clamp never fires, and every
    leg joint ends inside its margin. The paper's method alone clamps the hips instead."""
    rmc = ResolvedMomentumControl.from_config(plant, RmcConfig(), idle_hands="ride")
    twists = np.zeros(36)
    twists[twist_slice("torso")] = np.r_[w, 0.0, 0.0, 0.0]
    r_ref = rmc.centroidal_momentum_matrix(q_stand)[1]
    run, q_end = _drive(rmc, q_stand, twists, r_ref, 800)
    _check_walls_and_momentum(rmc, run, twists, r_ref)
    last = run[-1][1]
    limiting = last.limiting_joint["torso"]
    assert last.twist_scale["torso"] < 1e-6 and limiting in JOINT_NAMES[:12]      # a leg joint
    _check_smooth_wall(rmc, run, limiting)
    assert np.abs(last.v).max() < 1e-6                       # stopped
    legs = slice(0, 12)
    assert np.all(q_end[7:][legs] >= rmc.q_lower[legs] + rmc.joint_margin - 1e-9)
    assert np.all(q_end[7:][legs] <= rmc.q_upper[legs] - rmc.joint_margin + 1e-9)
    plain = ResolvedMomentumControl.from_config(plant, RmcConfig(), idle_hands="ride", limit_joints=False)
    run_plain, _ = _drive(plain, q_stand, twists, r_ref, 800)
    assert any(sol.at_limit[legs].any() for _, sol in run_plain)


def test_a_command_away_from_the_wall_is_not_scaled(plant, rmc, paper, q_stand):
    """At the elbow's wall, the reverse command (hand toward the shoulder at 0.05 m/s, within the
    elbow's velocity limit near the stretch) and no command are not scaled: alpha = 1 for every
    target, and the solve is the paper's."""
    away = np.r_[0.0, 0.0, 0.0, 0.2 * _hand_away_from_shoulder(plant, q_stand)]
    twists = np.zeros(36)
    twists[twist_slice("right_hand")] = away
    r_ref = rmc.centroidal_momentum_matrix(q_stand)[1]
    _, q_wall = _drive(rmc, q_stand, twists, r_ref, 300)
    j = JOINT_NAMES.index("r_elbow")
    assert rmc.rate_window(q_wall)[1][j] < 1e-6              # at the wall: no speed left toward it
    assert rmc.solve(q_wall, twists, r_ref, True, True).twist_scale["right_hand"] < 1e-6
    for command in (-0.25 * away, np.zeros(6)):
        twists[twist_slice("right_hand")] = command
        sol = rmc.solve(q_wall, twists, r_ref, True, True)
        assert all(a == 1.0 for a in sol.twist_scale.values()) and not any(sol.limiting_joint.values())
        np.testing.assert_array_equal(sol.v, paper.solve(q_wall, twists, r_ref, True, True).v)
        assert sol.v[6 + j] <= 0.0                           # the elbow moves inward (or not at all)


def test_scaled_solves_keep_eq2_eq3_and_the_windows(plant, rmc):
    """Random configurations (many joints at their walls) and commands: each joint whose momentum
    term v_0 is inside its window stays inside it; S h = S h_ref; each undamped limb follows its
    scaled twist exactly (support feet: zero)."""
    rng = np.random.default_rng(8)
    n_scaled = 0
    for k in range(30):
        q = random_q(plant, rng, rmc=rmc)
        twists = random_twists(rng)
        r_ref = rmc.centroidal_momentum_matrix(q)[1] + rng.normal(0, 0.01, 3)
        left, right = bool(k % 2), bool(k % 3 == 0)
        sol = rmc.solve(q, twists, r_ref, left, right)
        _, v0, _ = rmc.target_contributions(q, twists, r_ref, left, right)
        inside = (v0[6:] <= sol.rate_upper + 1e-9) & (v0[6:] >= sol.rate_lower - 1e-9)
        vj = sol.v[6:]
        assert np.all((vj[inside] <= sol.rate_upper[inside] + 1e-9) & (vj[inside] >= sol.rate_lower[inside] - 1e-9))
        rows = sol.selected_rows
        np.testing.assert_allclose(sol.h[rows], sol.h_ref[rows], atol=1e-9)
        np.testing.assert_allclose(sol.h, sol.A_G @ sol.v, atol=1e-12)
        n_scaled += min(sol.twist_scale.values()) < 1.0
        J = jacobians(plant, q)
        limbs = (("right_leg", "right_foot", right), ("left_leg", "left_foot", left),
                 ("right_arm", "right_hand", False), ("left_arm", "left_hand", False))
        for i, (limb, target, support) in enumerate(limbs):
            expected = 0.0 if support else sol.twist_scale[target] * twists[twist_slice(target)]
            np.testing.assert_allclose(sol.V_ref[limb], expected, atol=1e-15)
            if sol.damping_sq[i] == 0.0:
                np.testing.assert_allclose(J[limb] @ sol.v, expected, atol=1e-9)
        np.testing.assert_allclose(sol.V_ref["torso"], sol.twist_scale["torso"] * twists[twist_slice("torso")])
        for name in HELD_JOINTS:
            assert sol.v[6 + JOINT_NAMES.index(name)] == 0.0
    assert n_scaled >= 3


def test_momentum_term_into_a_limit_falls_back_to_the_reported_clamp(plant, q_stand):
    """A CoM reference 30 cm up stretches both knees past their walls by the momentum term alone
    (the operator is not to blame): the clamp in integrate is the last resort and is reported;
    the commands that push the knees further are scaled to zero."""
    rmc = ResolvedMomentumControl.from_config(plant, RmcConfig(), idle_hands="ride")
    r_ref = rmc.centroidal_momentum_matrix(q_stand)[1] + [0.0, 0.0, 0.3]
    twists = np.zeros(36)
    twists[twist_slice("torso")] = [0.0, 0.2, 0.0, 0.0, 0.0, 0.0]
    run, q_end = _drive(rmc, q_stand, twists, r_ref, 40)
    clamped = [sol for _, sol in run if sol.at_limit.any()]
    assert clamped and {"r_knee", "l_knee"} <= set(clamped[0].clamped_joints)
    assert q_end[7 + JOINT_NAMES.index("r_knee")] == rmc.q_lower[JOINT_NAMES.index("r_knee")]
    assert clamped[0].twist_scale["torso"] == 0.0 and clamped[0].limiting_joint["torso"] in JOINT_NAMES[:12]
    assert max(np.abs(s.h_realized - s.h).max() for s in clamped) > 1e-6


def test_limit_joints_off_is_the_paper_method(plant, rmc, paper):
    """limit_joints=False: no windows, no scaling; the same v as the limited solve wherever that one
    is not scaled, and the unscaled v = v_0 + sum v_t where it is."""
    rng = np.random.default_rng(12)
    for _ in range(20):
        q = random_q(plant, rng, rmc=paper)
        twists = random_twists(rng)
        r_ref = paper.centroidal_momentum_matrix(q)[1] + rng.normal(0, 0.01, 3)
        sol_p, sol_l = paper.solve(q, twists, r_ref, True, False), rmc.solve(q, twists, r_ref, True, False)
        assert sol_p.rate_lower is None and sol_p.rate_upper is None
        assert all(a == 1.0 for a in sol_p.twist_scale.values()) and not any(sol_p.limiting_joint.values())
        if min(sol_l.twist_scale.values()) == 1.0:
            np.testing.assert_array_equal(sol_p.v, sol_l.v)
        v, v0, parts = rmc.target_contributions(q, twists, r_ref, True, False)
        np.testing.assert_array_equal(sol_p.v, v)
        q_p, step_p = paper.step(q, twists, r_ref, True, False, 10 * DT)
        np.testing.assert_array_equal(q_p, paper.integrate(q, sol_p.v, 10 * DT)[0])


def test_joint_limit_parameters_are_validated(plant):
    for kwargs, name in (({"joint_margin": -0.01}, "joint_margin"), ({"joint_margin": float("nan")}, "joint_margin"),
                         ({"joint_band": 0.0}, "joint_band"), ({"joint_band": float("inf")}, "joint_band"),
                         ({"joint_speed_fraction": 0.0}, "joint_speed_fraction"),
                         ({"joint_speed_fraction": 1.5}, "joint_speed_fraction"),
                         ({"limit_joints": "yes"}, "limit_joints")):
        with pytest.raises(ValueError, match=name):
            ResolvedMomentumControl(plant, **kwargs)


def test_from_config_picks_up_the_joint_limit_fields(plant):
    config = SimpleNamespace(k=10.0, selection=["Px", "Py", "Pz", "Lz"], L_ref=[0, 0, 0], damping=0.01,
                             limit_joints=False, joint_margin=0.1, joint_band=0.2, joint_speed_fraction=0.5)
    rmc = ResolvedMomentumControl.from_config(plant, config)
    assert (rmc.limit_joints, rmc.joint_margin, rmc.joint_band, rmc.joint_speed_fraction) == (False, 0.1, 0.2, 0.5)
    np.testing.assert_allclose(rmc.vmax, 3.0)
    assert ResolvedMomentumControl.from_config(plant, config, joint_band=0.3).joint_band == 0.3
    default = ResolvedMomentumControl.from_config(plant, SimpleNamespace(k=10.0, selection=["Px"], L_ref=[0, 0, 0],
                                                                         damping=0.01))
    assert (default.limit_joints, default.joint_margin, default.joint_band, default.joint_speed_fraction) == \
        (True, 0.05, 0.15, 1.0)
