"""Tests of systems/rmc.py: Resolved Momentum Control on the reference model (no diagram)."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.scenario import MOMENTUM_COMPONENTS as SCENARIO_COMPONENTS, RmcConfig, Scenario
from diagrams.humanoid_diagram import initial_positions
from systems.humanoid_model import HALF_SITTING, JOINT_NAMES, add_humanoid, joint_vector
from systems.joystick import twist_slice
from systems.rmc import (LIMBS, MOMENTUM_COMPONENTS, MOMENTUM_ROW, ResolvedMomentumControl, quaternion_step,
                         selection_rows, zmp_from_momentum)
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix

DT = 0.005


@pytest.fixture(scope="module")
def rmc(plant):
    return ResolvedMomentumControl.from_config(plant, RmcConfig())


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
        frame = plant.GetBodyByName(limb.frame).body_frame() if limb.is_body else plant.GetFrameByName(limb.frame)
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
        frame = plant.GetBodyByName(limb.frame).body_frame() if limb.is_body else plant.GetFrameByName(limb.frame)
        r = frame.CalcPoseInWorld(ctx).translation() - q_stand[4:7]
        X = np.block([[np.eye(3), np.zeros((3, 3))], [-skew(r), np.eye(3)]])
        np.testing.assert_allclose(J[:, :6], X, atol=1e-12)


# ---------------------------------------------------------------- eq. (3) and (2)

@pytest.mark.parametrize("supports", [(True, True), (True, False), (False, True)])
def test_selected_momentum_and_twists_reproduced(plant, rmc, supports):
    rng = np.random.default_rng(hash(supports) % 1000)
    left, right = supports
    for _ in range(8):
        q = random_q(plant, rng, rmc=rmc)
        twists = random_twists(rng)
        r_ref = rng.normal(0, 0.05, 3) + q[4:7]
        sol = rmc.solve(q, twists, r_ref, left, right)
        assert np.all(sol.damping_sq == 0.0), "test configurations must be away from singularities"
        # Eq. (5) and the selection.
        _, p_G, m = rmc.centroidal_momentum_matrix(q)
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
    rmc = ResolvedMomentumControl(plant, rotation_weight=weight)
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
