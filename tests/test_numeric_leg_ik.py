"""The numeric leg IK (systems/balance/numeric_leg_ik.py) against the closed form on the project's
model and against forward kinematics on JVRC-1; and the robot registry
(models/robot_description.py: ROBOTS, robot_description, JVRC1) against JVRC-1's plant."""
import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from models.robot_description import HUMANOID, JVRC1, ROBOTS, LegGeometry, robot_description
from systems.balance.leg_ik import leg_ik
from systems.balance.numeric_leg_ik import LegIK, leg_iks, make_robot_plant

SIDES = ("right", "left")


@pytest.fixture(scope="module")
def jvrc1_plant():
    return make_robot_plant(JVRC1)


@pytest.fixture(scope="module")
def jvrc1_iks(jvrc1_plant):
    return leg_iks(jvrc1_plant, JVRC1)


def _half_sitting_leg(robot, side):
    return robot.joint_vector(robot.half_sitting)[robot.limb_slice(f"{side}_leg")]


def _full_q(robot, X_WB, joints):
    q = np.r_[RotationMatrix(X_WB.rotation()).ToQuaternion().wxyz(), X_WB.translation(), joints]
    assert len(q) == 7 + robot.num_joints
    return q


def _robot_sole_pose(plant, robot, side, X_WB, leg_q):
    """X_WS on the robot's own plant (not the solver's copy of the leg)."""
    context = plant.CreateDefaultContext()
    joints = robot.joint_vector(robot.half_sitting)
    joints[robot.limb_slice(f"{side}_leg")] = leg_q
    plant.SetPositions(context, _full_q(robot, X_WB, joints))
    return plant.GetFrameByName(robot.sole_frames[side]).CalcPoseInWorld(context)


def _pose_error(X, Y):
    """(position error (m), rotation error (rad)) between two poses."""
    return (float(np.linalg.norm(X.translation() - Y.translation())),
            float(X.rotation().InvertAndCompose(Y.rotation()).ToAngleAxis().angle()))


def _offset(X_WS0, d, yaw, roll, pitch):
    """The sole pose ``X_WS0`` moved by ``d`` (m, in W) and turned about its own axes."""
    return RigidTransform(X_WS0.rotation() @ RotationMatrix(RollPitchYaw(roll, pitch, yaw)),
                          X_WS0.translation() + d)


# ---- (a) the project's model: the closed form --------------------------------------------
@pytest.mark.parametrize("side", SIDES)
def test_agrees_with_the_closed_form_on_the_project_model(plant, side):
    ik = LegIK(plant, HUMANOID, side)
    q_half = _half_sitting_leg(HUMANOID, side)
    X_WB = RigidTransform(RollPitchYaw(0.05, -0.08, 0.3), [0.1, -0.2, 0.72])
    X_WS0 = ik.forward_in_world(X_WB, q_half)
    p_WB, R_WB = X_WB.translation(), X_WB.rotation().matrix()
    n = 0
    for dx in (-0.05, 0.0, 0.05):
        for dy in (-0.03, 0.03):
            for dz in (-0.03, 0.05):        # 3 cm lower stretches the knee to 0.33 rad
                for yaw in (-0.2, 0.2):
                    for roll, pitch in ((0.1, -0.1), (-0.1, 0.1)):
                        X_WS = _offset(X_WS0, [dx, dy, dz], yaw, roll, pitch)
                        closed = leg_ik(side, p_WB, R_WB, X_WS.translation(), X_WS.rotation().matrix())
                        assert np.all(ik.lower < closed) and np.all(closed < ik.upper)   # reachable
                        for q0 in (q_half, None):   # from half-sitting, and from the previous solve
                            q = ik.solve(X_WB, X_WS, q0=q0)
                            assert ik.converged and ik.position_error <= 1e-9 and ik.rotation_error <= 1e-9
                            np.testing.assert_allclose(q, closed, rtol=0, atol=1e-7)
                        n += 1
    assert n == 48


def test_the_solvers_leg_is_the_plants(plant, jvrc1_plant):
    """forward() of the solver's private copy of the chain is the robot plant's sole pose."""
    rng = np.random.default_rng(1)
    for robot, p in ((HUMANOID, plant), (JVRC1, jvrc1_plant)):
        for side in SIDES:
            ik = LegIK(p, robot, side)
            assert ik.joint_names == robot.limbs[f"{side}_leg"]
            for _ in range(5):
                X_WB = RigidTransform(RollPitchYaw(*rng.uniform(-0.3, 0.3, 3)), rng.uniform(-1, 1, 3))
                q = rng.uniform(ik.lower, ik.upper)
                X = _robot_sole_pose(p, robot, side, X_WB, q)
                np.testing.assert_allclose(ik.forward_in_world(X_WB, q).GetAsMatrix4(), X.GetAsMatrix4(),
                                           rtol=0, atol=1e-14)


# ---- (b) JVRC-1: FK(IK(X)) == X ----------------------------------------------------------
@pytest.mark.parametrize("side", SIDES)
def test_jvrc1_inverts_forward_kinematics_around_half_sitting(jvrc1_plant, jvrc1_iks, side):
    """Soles moved +-5 cm forward and sideways, 2 cm down to 5 cm up (the half-sitting
    pelvis is 0.819 m above the soles, straight legs put it at 0.854 m: 3.5 cm lower is
    the most a flat sole reaches), yawed +-0.2 rad and tilted +-0.1 rad."""
    ik = jvrc1_iks[side]
    rng = np.random.default_rng(7 if side == "left" else 8)
    q_half = _half_sitting_leg(JVRC1, side)
    for _ in range(40):
        X_WB = RigidTransform(RollPitchYaw(*rng.uniform(-0.1, 0.1, 3)), rng.uniform(-0.5, 0.5, 3))
        X_WS0 = _robot_sole_pose(jvrc1_plant, JVRC1, side, X_WB, q_half)
        X_WS = _offset(X_WS0, X_WB.rotation() @ rng.uniform([-0.05, -0.05, -0.02], [0.05, 0.05, 0.05]),
                       rng.uniform(-0.2, 0.2), *rng.uniform(-0.1, 0.1, 2))
        q = ik.solve(X_WB, X_WS, q0=q_half)
        assert ik.converged and ik.iterations <= 8
        assert np.all(ik.lower <= q) and np.all(q <= ik.upper)
        dp, dr = _pose_error(_robot_sole_pose(jvrc1_plant, JVRC1, side, X_WB, q), X_WS)
        assert dp <= 1e-8 and dr <= 1e-8, (dp, dr)
        # the same target as (p, R) pairs and base-relative: the same joints
        q2 = ik.solve((X_WB.translation(), X_WB.rotation().matrix()), (X_WS.translation(), X_WS.rotation()),
                      q0=q_half)
        np.testing.assert_allclose(q2, q, rtol=0, atol=1e-12)
        q3 = ik.solve_in_base(X_WB.inverse() @ X_WS, q0=q_half)
        np.testing.assert_allclose(q3, q, rtol=0, atol=1e-12)


def test_jvrc1_warm_start_tracks_a_moving_sole_in_two_steps(jvrc1_iks):
    """A sole moving ~1 mm and ~2 mrad per 5 ms tick: each tick, from the previous
    solution, takes at most two Newton steps to 1e-9 m / 1e-9 rad."""
    for side, ik in jvrc1_iks.items():
        q_half = _half_sitting_leg(JVRC1, side)
        X_BS0 = ik.forward(q_half)
        ik.solve_in_base(X_BS0, q0=q_half)
        assert ik.iterations == 0 and ik.converged
        for k in range(200):
            t = 0.005 * k
            X_BS = _offset(X_BS0, [0.04 * np.sin(4 * t), 0.03 * np.sin(3 * t), 0.02 * np.sin(5 * t)],
                           0.2 * np.sin(2 * t), 0.1 * np.sin(3 * t), 0.1 * np.sin(2.5 * t))
            q = ik.solve_in_base(X_BS)
            assert ik.converged and ik.iterations <= 2, (k, ik.iterations)
            dp, dr = _pose_error(ik.forward(q), X_BS)
            assert dp <= 1e-9 and dr <= 1e-9
        np.testing.assert_array_equal(ik.last_solution, q)


# ---- (c) out of reach ----------------------------------------------------------------------
def _cost(ik, X_BS, q):
    dp, dr = _pose_error(ik.forward(q), X_BS)
    return dp * dp + dr * dr


@pytest.mark.parametrize("robot_name", ["humanoid", "jvrc1"])
def test_out_of_reach_ends_at_the_nearest_pose(plant, jvrc1_plant, robot_name):
    robot = robot_description(robot_name)
    p = plant if robot is HUMANOID else jvrc1_plant
    for side in SIDES:
        ik = LegIK(p, robot, side)
        q_half = _half_sitting_leg(robot, side)
        X_BS0 = ik.forward(q_half)
        targets = [
            _offset(X_BS0, [0.3, 0.0, -0.3], 0.0, 0.0, 0.0),        # beyond the leg's length
            _offset(X_BS0, [0.0, 0.0, -0.1], 0.3, 0.0, 0.0),        # a little too low, yawed
            _offset(X_BS0, [0.0, 0.0, 0.0], 0.0, np.pi, 0.0),       # upside down: a half turn away
        ]
        for X_BS in targets:
            start = _cost(ik, X_BS, q_half)
            q = ik.solve_in_base(X_BS, q0=q_half)
            assert np.all(np.isfinite(q)) and not ik.converged
            assert np.all(ik.lower <= q) and np.all(q <= ik.upper)
            cost = _cost(ik, X_BS, q)
            assert cost < start
            assert ik.position_error ** 2 + ik.rotation_error ** 2 == pytest.approx(cost, rel=1e-6)
            # a least-squares minimum: no joint's small move within its limits does better
            for i in range(6):
                for h in (-1e-4, 1e-4):
                    moved = q.copy()
                    moved[i] += h
                    if ik.lower[i] <= moved[i] <= ik.upper[i]:
                        assert _cost(ik, X_BS, moved) >= cost - 1e-12, (robot_name, side, i, h)
        # a NaN target or start: no NaN out
        q = ik.solve_in_base((np.full(3, np.nan), np.eye(3)), q0=q_half)
        assert np.all(np.isfinite(q)) and not ik.converged
        q = ik.solve_in_base(X_BS0, q0=np.full(6, np.nan))
        assert np.all(np.isfinite(q)) and ik.converged


# ---- (d) joint limits ----------------------------------------------------------------------
def test_joint_limits_hold(jvrc1_plant, jvrc1_iks):
    rng = np.random.default_rng(3)
    for side, ik in jvrc1_iks.items():
        for name, lo, hi in zip(ik.joint_names, ik.lower, ik.upper):
            joint = jvrc1_plant.GetJointByName(name)
            assert (lo, hi) == (joint.position_lower_limits()[0], joint.position_upper_limits()[0])
        q_half = _half_sitting_leg(JVRC1, side)
        X_BS0 = ik.forward(q_half)
        # the sole's yaw is the hip yaw's (the ankle pitches and rolls only): turning the
        # sole 1.2 rad leaves the hip yaw at its upper limit (0.785 rad right, 0.524 left)
        yaw = ik.joint_names.index(f"{side[0].upper()}_HIP_Y")
        q = ik.solve_in_base(_offset(X_BS0, [0, 0, 0], 1.2, 0, 0), q0=q_half)
        assert not ik.converged and q[yaw] == ik.upper[yaw]
        assert np.all(ik.lower <= q) and np.all(q <= ik.upper)
        assert ik.upper[yaw] == pytest.approx(0.785398163397 if side == "right" else 0.523598775598)
        # a start outside the limits is clamped; far targets stay within them
        q = ik.solve_in_base(X_BS0, q0=ik.upper + 1.0)
        assert ik.converged and np.all(ik.lower <= q) and np.all(q <= ik.upper)
        for _ in range(30):
            X_BS = _offset(X_BS0, rng.uniform(-0.4, 0.4, 3), *rng.uniform(-1.0, 1.0, 3))
            q = ik.solve_in_base(X_BS, q0=rng.uniform(ik.lower, ik.upper))
            assert np.all(np.isfinite(q)) and np.all(ik.lower <= q) and np.all(q <= ik.upper)


# ---- (e) the robot registry and JVRC-1's description ------------------------------------
def test_robot_description_names_the_robots():
    assert ROBOTS == {"humanoid": HUMANOID, "jvrc1": JVRC1}
    assert robot_description("humanoid") is HUMANOID and robot_description("jvrc1") is JVRC1
    for bad in ("nope", "JVRC1", None):
        with pytest.raises(ValueError, match=r"^robot: .* must be one of humanoid, jvrc1$"):
            robot_description(bad)
    assert isinstance(HUMANOID.leg, LegGeometry) and JVRC1.leg is None
    with pytest.raises(ValueError, match="side"):
        LegIK(None, JVRC1, "middle")


def test_jvrc1_description_is_its_plants(jvrc1_plant):
    p = jvrc1_plant
    actuated = tuple(p.get_joint_actuator(i).joint().name() for i in p.GetJointActuatorIndices())
    assert JVRC1.joint_names == actuated
    for i, name in enumerate(JVRC1.joint_names):
        assert p.GetJointByName(name).position_start() == 7 + i, name
    assert p.num_positions() == 7 + JVRC1.num_joints == 39
    (base,) = [p.get_body(i) for i in p.GetFloatingBaseBodies()]
    assert base.name() == JVRC1.base_body
    grouped = [j for joints in JVRC1.joint_groups.values() for j in joints]
    assert sorted(grouped) == sorted(JVRC1.joint_names)
    assert set(JVRC1.joint_groups) == set(HUMANOID.joint_groups)     # one pd_gains map fits both
    for limb, joints in JVRC1.limbs.items():
        JVRC1.limb_slice(limb)
        for parent, child in zip(joints, joints[1:]):
            assert p.GetJointByName(child).parent_body().index() == p.GetJointByName(parent).child_body().index()
    assert {k: len(v) for k, v in JVRC1.limbs.items()} == {
        "right_leg": 6, "left_leg": 6, "right_arm": 7, "left_arm": 7, "chest": 3, "neck": 3}
    context = p.CreateDefaultContext()
    for side in SIDES:
        sole = p.GetFrameByName(JVRC1.sole_frames[side])
        assert sole.body().index() == p.GetJointByName(JVRC1.limbs[f"{side}_leg"][-1]).child_body().index()
        assert p.HasFrameNamed(JVRC1.hand_frames[side])
        assert p.GetFrameByName(JVRC1.hand_frames[side]).body().index() == \
            p.GetJointByName(JVRC1.limbs[f"{side}_arm"][-1]).child_body().index()
    assert p.HasFrameNamed(JVRC1.head_frame)
    # half-sitting: within the limits, soles flat, CoM above the centre of the feet, pelvis
    # height within the stance range
    lower, upper = p.GetPositionLowerLimits()[7:], p.GetPositionUpperLimits()[7:]
    joints = JVRC1.joint_vector(JVRC1.half_sitting)
    assert np.all(lower <= joints) and np.all(joints <= upper)
    p.SetPositions(context, np.r_[1.0, np.zeros(6), joints])
    soles = {s: p.GetFrameByName(JVRC1.sole_frames[s]).CalcPoseInWorld(context) for s in SIDES}
    for X in soles.values():
        np.testing.assert_allclose(X.rotation().matrix(), np.eye(3), atol=1e-9)
    centre = np.mean([soles[s].multiply(np.r_[JVRC1.sole_center(s), 0.0]) for s in SIDES], axis=0)
    np.testing.assert_allclose(p.CalcCenterOfMassPositionInWorld(context)[:2], centre[:2], atol=5e-4)
    pelvis = -soles["left"].translation()[2]
    assert pelvis == pytest.approx(0.819, abs=1e-3)
    lo, hi = JVRC1.waist_height_range
    assert lo < pelvis < hi
