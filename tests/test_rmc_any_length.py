"""RMC on limbs of any length (systems/motion/rmc.py, "Limbs of any length"): JVRC-1's seven-joint
arms (damped minimum-norm inverse), three-joint neck (square) and six-joint legs, checked
against Drake's Jacobians; the project's model keeps its stacked square solve."""
import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from diagrams.humanoid_diagram import initial_positions
from diagrams.scenario import Scenario
from models.robot_description import HUMANOID, JVRC1
from systems.humanoid_model import make_reference_plant
from systems.operator.joystick import twist_slice
from systems.motion.rmc import MOMENTUM_ROW, ResolvedMomentumControl, held_joints, limbs_of


@pytest.fixture(scope="module")
def plant():
    return make_reference_plant(JVRC1)


@pytest.fixture(scope="module")
def q_half(plant):
    return initial_positions(plant, Scenario(robot="jvrc1"), JVRC1)


@pytest.fixture(scope="module")
def q0(q_half):
    """Half-sitting with the wrists rolled 0.5 rad: JVRC-1's arms in half-sitting are singular
    (ELBOW_Y and WRIST_Y collinear at WRIST_R = 0, test_the_half_sitting_arms_are_singular_and_damped)."""
    q = q_half.copy()
    for name, angle in (("R_WRIST_R", 0.5), ("L_WRIST_R", -0.5)):
        q[7 + JVRC1.joint_names.index(name)] = angle
    return q


def paper(plant, **kw):
    return ResolvedMomentumControl(plant, limit_joints=False, rotation_weight=1.0, robot=JVRC1, **kw)


def jacobians(plant, q):
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    W = plant.world_frame()
    return {l.name: plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, plant.GetFrameByName(l.frame),
                                                      np.zeros(3), W, W) for l in limbs_of(JVRC1)}


def test_the_structure_is_solved_limb_by_limb(plant):
    rmc = paper(plant)
    assert not rmc._stacked
    assert ResolvedMomentumControl(make_reference_plant(HUMANOID))._stacked
    assert [len(l.joints) for l in rmc.limbs] == [6, 6, 7, 7, 3]
    assert held_joints(JVRC1) == JVRC1.limbs["chest"]      # the waist is held, like the humanoid's chest


@pytest.mark.parametrize("supports", [(True, True), (True, False), (False, True)])
def test_twists_and_selected_momentum_are_met(plant, q0, supports):
    rmc = paper(plant)
    rng = np.random.default_rng(7 + supports[0] + 2 * supports[1])
    left, right = supports
    for _ in range(4):
        q = q0.copy()
        q[7:] += rng.normal(0.0, 0.05, JVRC1.num_joints)
        twists = rng.normal(0.0, 0.2, 36)
        r_ref = q[4:7] + rng.normal(0.0, 0.03, 3)
        sol = rmc.solve(q, twists, r_ref, left, right)
        assert np.all(sol.damping_sq == 0.0)
        rows = [MOMENTUM_ROW[s] for s in ("Px", "Py", "Pz", "Lz")]
        np.testing.assert_allclose(sol.h[rows], sol.h_ref[rows], atol=1e-9)
        J = jacobians(plant, q)
        v = sol.v
        for limb, target, support in (("right_leg", "right_foot", right), ("left_leg", "left_foot", left)):
            want = np.zeros(6) if support else twists[twist_slice(target)]
            np.testing.assert_allclose(J[limb] @ v, want, atol=1e-9)
        for limb, target in (("right_arm", "right_hand"), ("left_arm", "left_hand")):
            np.testing.assert_allclose(J[limb] @ v, twists[twist_slice(target)], atol=1e-9)
        # a three-joint neck meets all three components of the head's angular command
        np.testing.assert_allclose(J["head"][:3] @ v, twists[twist_slice("head")][:3], atol=1e-9)
        for name in JVRC1.limbs["chest"]:
            assert v[6 + JVRC1.joint_names.index(name)] == 0.0
        assert sol.theta_dot["right_arm"].shape == (7,) and sol.theta_dot["head"].shape == (3,)


def test_the_arms_rates_are_the_minimum_norm_ones(plant, q0):
    """Undamped, a seven-joint arm's J^# is the pseudo-inverse: its rates have no part in J's null space."""
    rmc = paper(plant)
    twists = np.zeros(36)
    twists[twist_slice("right_hand")] = [0.1, -0.2, 0.05, 0.05, 0.02, -0.03]
    sol = rmc.solve(q0, twists, q0[4:7], True, True)
    J = jacobians(plant, q0)["right_arm"]
    cols = [6 + JVRC1.joint_names.index(n) for n in JVRC1.limbs["right_arm"]]
    Jl = J[:, cols]
    np.testing.assert_allclose(Jl @ sol.theta_dot["right_arm"] + J[:, :6] @ sol.V_B,
                               twists[twist_slice("right_hand")], atol=1e-9)
    null = np.linalg.svd(Jl)[2][-1]          # the arm's self-motion direction
    assert abs(null @ sol.theta_dot["right_arm"]) < 1e-9


def test_the_half_sitting_arms_are_singular_and_damped(plant, q_half):
    """At JVRC-1's half-sitting (WRIST_R = 0) ELBOW_Y and WRIST_Y are collinear: the 6x7 arm
    Jacobian has rank 5, s_min = 0, and the damped inverse keeps the rates bounded
    (|theta_dot| <= |V| / (2 damping) along the lost direction)."""
    rmc = paper(plant, damping=0.01)
    twists = np.zeros(36)
    twists[twist_slice("right_hand")] = [0.1, -0.2, 0.05, 0.05, 0.02, -0.03]
    sol = rmc.solve(q_half, twists, q_half[4:7], True, True)
    assert sol.sigma_min[2] < 1e-6 and sol.damping_sq[2] == pytest.approx(0.01 ** 2)
    assert np.all(np.isfinite(sol.v))
    assert np.linalg.norm(sol.theta_dot["right_arm"]) < np.linalg.norm(twists[twist_slice("right_hand")]) / (2 * 0.01)
    rows = [MOMENTUM_ROW[c] for c in ("Px", "Py", "Pz", "Lz")]
    np.testing.assert_allclose(sol.h[rows], sol.h_ref[rows], atol=1e-9)   # eq. (3) stays exact


def test_steps_stay_finite_with_joint_limits(plant, q0):
    rmc = ResolvedMomentumControl(plant, robot=JVRC1)
    rng = np.random.default_rng(3)
    q = q0.copy()
    twists = rng.normal(0.0, 0.1, 36)
    for _ in range(50):
        q, sol = rmc.step(q, twists, q0[4:7], True, True, 0.005)
    assert np.all(np.isfinite(q))
    assert np.all(sol.rate_lower - 1e-9 <= sol.v[6:]) and np.all(sol.v[6:] <= sol.rate_upper + 1e-9)
