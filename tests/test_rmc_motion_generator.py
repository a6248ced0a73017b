"""Tests of systems/motion/rmc_motion_generator.py: the RMC LeafSystem with fixed inputs."""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator

from diagrams.humanoid_diagram import initial_positions
from diagrams.scenario import RmcConfig, Scenario
from systems.humanoid_model import JOINT_NAMES
from systems.operator.joystick import TARGETS, twist_slice
from systems.motion.rmc import ResolvedMomentumControl, zmp_from_momentum
from systems.motion.rmc_motion_generator import ReferenceKinematics, RmcMotionGenerator

PERIOD = 0.005


@pytest.fixture(scope="module")
def q0(plant):
    return initial_positions(plant, Scenario())


@pytest.fixture(scope="module")
def gen(q0):
    return RmcMotionGenerator(RmcConfig(), q0, PERIOD)


def _context(gen, twists=None, r_ref=None, feet=(1.0, 1.0)):
    ctx = gen.CreateDefaultContext()
    gen.get_target_twists_input_port().FixValue(ctx, np.zeros(36) if twists is None else twists)
    com0 = gen.get_com_ref_output_port().Eval(ctx).copy()
    gen.get_r_ref_input_port().FixValue(ctx, com0 if r_ref is None else r_ref)
    gen.get_support_feet_input_port().FixValue(ctx, np.asarray(feet, dtype=float))
    return ctx, com0


def _tick(gen, ctx):
    """Applies one periodic discrete update (the tick) to ``ctx``."""
    ctx.SetDiscreteState(gen.EvalUniquePeriodicDiscreteUpdate(ctx).Clone())


def _simulate(gen, ctx, t):
    """Runs ``ctx`` to time t: the updates at 0, period, ..., < t."""
    sim = Simulator(gen, ctx)
    sim.AdvanceTo(t)
    return sim


PORT_SIZES_IN = {"target_twists": 36, "r_ref": 3, "support_feet": 2, "reanchor": 41}
PORT_SIZES_OUT = {"q_ref": 30, "v_ref": 30, "desired_state": 60, "base_pose_ref": 7, "waist_rpy_ref": 3,
                  "com_ref": 3, "zmp_ref": 2, "momentum_ref": 6, "sole_poses_ref": 8, "twist_scale": 6,
                  "limiting_joint": 6}


def test_ports(gen):
    for name, n in PORT_SIZES_IN.items():
        assert gen.GetInputPort(name).size() == n
    for name, n in PORT_SIZES_OUT.items():
        assert gen.GetOutputPort(name).size() == n
    assert gen.get_desired_state_output_port().get_name() == "desired_state"
    assert gen.get_sole_poses_ref_output_port().get_name() == "sole_poses_ref"
    for name in PORT_SIZES_IN:
        assert name in gen.__doc__
    for name in PORT_SIZES_OUT:
        assert f"``{name}``" in gen.__doc__
    assert "``reference_kinematics``" in gen.__doc__
    assert gen.get_reference_kinematics_output_port().get_name() == "reference_kinematics"
    assert gen.get_twist_scale_output_port().get_name() == "twist_scale"
    assert gen.get_limiting_joint_output_port().get_name() == "limiting_joint"


def test_initial_outputs(gen, plant, q0):
    ctx, com0 = _context(gen)
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q0)
    np.testing.assert_allclose(gen.get_q_ref_output_port().Eval(ctx), q0[7:])
    np.testing.assert_allclose(gen.get_v_ref_output_port().Eval(ctx), 0.0)
    np.testing.assert_allclose(gen.get_desired_state_output_port().Eval(ctx), np.r_[q0[7:], np.zeros(30)])
    np.testing.assert_allclose(gen.get_base_pose_ref_output_port().Eval(ctx), q0[:7])
    np.testing.assert_allclose(com0, plant.CalcCenterOfMassPositionInWorld(pc), atol=1e-12)
    np.testing.assert_allclose(gen.get_zmp_ref_output_port().Eval(ctx), com0[:2], atol=1e-12)
    np.testing.assert_allclose(gen.get_momentum_ref_output_port().Eval(ctx), 0.0)
    sp = gen.get_sole_poses_ref_output_port().Eval(ctx)
    for i, frame in enumerate(("l_sole", "r_sole")):
        X = plant.GetFrameByName(frame).CalcPoseInWorld(pc)
        np.testing.assert_allclose(sp[4 * i:4 * i + 3], X.translation(), atol=1e-12)
        assert sp[4 * i + 3] == pytest.approx(RollPitchYaw(X.rotation()).yaw_angle(), abs=1e-12)
    assert sp[1] > 0 > sp[5]   # left first
    np.testing.assert_array_equal(gen.get_twist_scale_output_port().Eval(ctx), np.ones(6))
    np.testing.assert_array_equal(gen.get_limiting_joint_output_port().Eval(ctx), -np.ones(6))


def test_one_tick_matches_the_math(gen, plant, q0):
    rng = np.random.default_rng(2)
    twists = rng.uniform(-0.1, 0.1, 36)
    ctx, com0 = _context(gen, twists, None, (1.0, 0.0))
    r_ref = com0 + [0.01, -0.02, 0.0]
    gen.get_r_ref_input_port().FixValue(ctx, r_ref)
    _tick(gen, ctx)
    rmc = ResolvedMomentumControl.from_config(plant, RmcConfig())
    q1, sol = rmc.step(q0, twists, r_ref, True, False, PERIOD)
    np.testing.assert_allclose(gen.reference_positions(ctx), q1, atol=1e-14)
    np.testing.assert_allclose(gen.get_q_ref_output_port().Eval(ctx), q1[7:], atol=1e-14)
    np.testing.assert_allclose(gen.get_v_ref_output_port().Eval(ctx), sol.v_realized[6:], atol=1e-12)
    np.testing.assert_allclose(gen.get_desired_state_output_port().Eval(ctx),
                               np.r_[q1[7:], sol.v_realized[6:]], atol=1e-12)
    np.testing.assert_allclose(gen.get_base_pose_ref_output_port().Eval(ctx), q1[:7], atol=1e-14)
    h = gen.get_momentum_ref_output_port().Eval(ctx)
    np.testing.assert_allclose(h, sol.h_realized, atol=1e-12)
    np.testing.assert_allclose(h[[2, 3, 4, 5]], sol.h_ref[[2, 3, 4, 5]], atol=1e-9)
    rpy = RollPitchYaw(Quaternion(q1[:4])).vector()
    np.testing.assert_allclose(gen.get_waist_rpy_ref_output_port().Eval(ctx), rpy, atol=1e-12)
    # ZMP from the momentum rate of this first tick (from rest).
    com1 = gen.get_com_ref_output_port().Eval(ctx)
    P_dot = sol.h_realized[3:] / PERIOD
    np.testing.assert_allclose(gen.get_zmp_ref_output_port().Eval(ctx),
                               zmp_from_momentum(com1, P_dot, sol.mass), atol=1e-12)
    assert np.linalg.norm(gen.get_zmp_ref_output_port().Eval(ctx) - com1[:2]) > 1e-3
    np.testing.assert_array_equal(gen.get_twist_scale_output_port().Eval(ctx), [sol.twist_scale[t] for t in TARGETS])
    np.testing.assert_array_equal(gen.get_limiting_joint_output_port().Eval(ctx),
                                  [JOINT_NAMES.index(sol.limiting_joint[t]) if sol.limiting_joint[t] else -1
                                   for t in TARGETS])


def test_support_feet_input_holds_the_feet(gen):
    """A support foot's command is ignored; a free foot follows it."""
    twists = np.zeros(36)
    twists[twist_slice("right_foot")] = [0, 0, 0, 0.05, 0, 0.05]
    ctx, _ = _context(gen, twists, None, (1.0, 1.0))
    sp0 = gen.get_sole_poses_ref_output_port().Eval(ctx).copy()
    _simulate(gen, ctx, 0.1)
    sp = gen.get_sole_poses_ref_output_port().Eval(ctx)
    np.testing.assert_allclose(sp, sp0, atol=1e-9)
    ctx, _ = _context(gen, twists, None, (1.0, 0.0))
    _simulate(gen, ctx, 0.1)   # ticks at 0, 5, ..., 95 ms: 20 steps
    sp = gen.get_sole_poses_ref_output_port().Eval(ctx)
    np.testing.assert_allclose(sp[4:7] - sp0[4:7], [0.005, 0, 0.005], atol=2e-5)
    np.testing.assert_allclose(sp[:4], sp0[:4], atol=2e-5)   # left support: only O(dt^2) drift


def test_com_converges_with_time_constant_one_over_k(gen, q0):
    ctx, com0 = _context(gen)
    r_ref = com0 + [0.02, -0.03, -0.01]
    gen.get_r_ref_input_port().FixValue(ctx, r_ref)
    e0 = np.linalg.norm(r_ref - com0)
    sim = Simulator(gen, ctx)
    sim.Initialize()
    ratios = {}
    for t in (0.1, 0.5, 1.0):
        sim.AdvanceTo(t)
        # Updates at 0, ..., t - period have run: t / period steps; the reference model's
        # explicit Euler step gives (1 - k dt)^(t/dt) = 0.3585 at 0.1 s for k dt = 0.05.
        e = r_ref - gen.get_com_ref_output_port().Eval(ctx)
        ratios[t] = np.linalg.norm(e) / e0
        # Direction preserved: the error shrinks along r_ref - r_c(0).
        assert np.dot(e, r_ref - com0) > 0.99 * np.linalg.norm(e) * e0
    assert ratios[0.1] == pytest.approx(math.exp(-1.0), rel=0.05)
    assert ratios[0.5] < 0.01
    assert ratios[1.0] < 1e-4
    # The feet stayed put (both supports) and the solution is finite.
    assert np.all(np.isfinite(gen.reference_positions(ctx)))


def test_validation(q0):
    with pytest.raises(ValueError, match="selection"):
        RmcMotionGenerator(RmcConfig(selection=["Px", "Mz"]), q0)
    with pytest.raises(ValueError, match="q0"):
        RmcMotionGenerator(RmcConfig(), q0[:30])
    with pytest.raises(ValueError, match="period"):
        RmcMotionGenerator(RmcConfig(), q0, period=0.0)
    with pytest.raises(ValueError, match="config"):
        RmcMotionGenerator(object(), q0)


def test_kinematics_cache_depends_on_state_only(gen):
    """Changing an input does not change the state-derived outputs until the next tick."""
    ctx, com0 = _context(gen)
    zmp0 = gen.get_zmp_ref_output_port().Eval(ctx).copy()
    gen.get_r_ref_input_port().FixValue(ctx, com0 + [0.1, 0, 0])
    np.testing.assert_array_equal(gen.get_com_ref_output_port().Eval(ctx), com0)
    np.testing.assert_array_equal(gen.get_zmp_ref_output_port().Eval(ctx), zmp0)



def _waist_turn_after_com_shift(q0, **config):
    """Reference waist rpy change (rad) after a 3 cm forward, 5 cm sideways CoM shift, both feet down."""
    gen = RmcMotionGenerator(RmcConfig(**config), q0, PERIOD)
    ctx, com0 = _context(gen)
    gen.get_r_ref_input_port().FixValue(ctx, com0 + [0.03, -0.05, 0.0])
    _simulate(gen, ctx, 1.5)
    np.testing.assert_allclose(gen.get_com_ref_output_port().Eval(ctx)[:2], com0[:2] + [0.03, -0.05], atol=1e-3)
    rpy0 = RollPitchYaw(Quaternion(q0[:4] / np.linalg.norm(q0[:4]))).vector()
    return np.abs(gen.get_waist_rpy_ref_output_port().Eval(ctx) - rpy0)


def test_weighted_inverse_shifts_the_com_by_translating_not_tilting(q0):
    plain = _waist_turn_after_com_shift(q0, rotation_weight=1.0, idle_hands="hold")
    weighted = _waist_turn_after_com_shift(q0, rotation_weight=10.0, idle_hands="hold")
    assert weighted[:2].max() < 0.5 * plain[:2].max()


def test_idle_hands_ride_avoid_the_yaw_that_fixed_hands_force(q0):
    hold = _waist_turn_after_com_shift(q0, idle_hands="hold")
    ride = _waist_turn_after_com_shift(q0, idle_hands="ride")
    assert hold[2] > 0.05          # Lz = 0 with hands fixed in W yaws the waist
    assert ride[2] < hold[2] / 3


def test_a_reanchor_request_replaces_the_reference_configuration_once(gen, q0):
    ctx, com0 = _context(gen)
    q_new = q0.copy()
    q_new[4:7] += [0.2, -0.01, 0.0]          # the whole model 20 cm ahead
    request = np.zeros(41)
    request[0], request[1:38], request[38:] = 1.0, q_new, com0 + [0.2, -0.01, 0.0]
    gen.get_reanchor_input_port().FixValue(ctx, request)
    gen.get_r_ref_input_port().FixValue(ctx, com0 + [0.2, -0.01, 0.0])
    ctx.SetDiscreteState(gen.EvalUniquePeriodicDiscreteUpdate(ctx))
    np.testing.assert_allclose(gen.reference_positions(ctx), q_new, atol=1e-12)
    np.testing.assert_array_equal(gen.get_v_ref_output_port().Eval(ctx), 0.0)
    np.testing.assert_allclose(gen.get_com_ref_output_port().Eval(ctx), com0 + [0.2, -0.01, 0.0], atol=1e-9)
    # the same count again: the generator integrates from there (r_ref is its CoM: it stays)
    ctx.SetDiscreteState(gen.EvalUniquePeriodicDiscreteUpdate(ctx))
    np.testing.assert_allclose(gen.reference_positions(ctx)[4:7], q_new[4:7], atol=1e-6)


def _stretch_right_arm(plant, q0, speed=0.2):
    """Target twists driving the right hand at ``speed`` (m/s) away from its shoulder (the arm stretches)."""
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q0)
    d = (plant.GetFrameByName("r_hand").CalcPoseInWorld(pc).translation()
         - plant.GetBodyByName("r_shoulder_pitch_link").EvalPoseInWorld(pc).translation())
    twists = np.zeros(36)
    twists[twist_slice("right_hand")][3:] = speed * d / np.linalg.norm(d)
    return twists


def test_twist_scale_and_limiting_joint_report_the_elbow_wall(gen, plant, q0):
    """The right hand driven toward full stretch for 1 s: its twist scale falls to 0, set by r_elbow,
    the elbow stops at its wall (limit 0 rad less 0.05 rad); the other targets are not scaled.
    The ports are state: changing the command changes them only at the next tick."""
    ctx, _ = _context(gen, _stretch_right_arm(plant, q0))
    _simulate(gen, ctx, 1.0)
    scale = gen.get_twist_scale_output_port().Eval(ctx)
    joint = gen.get_limiting_joint_output_port().Eval(ctx)
    k = TARGETS.index("right_hand")
    assert scale[k] < 1e-6 and joint[k] == JOINT_NAMES.index("r_elbow")
    assert np.all(np.delete(scale, k) == 1.0) and np.all(np.delete(joint, k) == -1)
    q_elbow = gen.get_q_ref_output_port().Eval(ctx)[JOINT_NAMES.index("r_elbow")]
    assert q_elbow == pytest.approx(-0.05, abs=1e-6)
    gen.get_target_twists_input_port().FixValue(ctx, np.zeros(36))
    np.testing.assert_array_equal(gen.get_twist_scale_output_port().Eval(ctx), scale)
    _tick(gen, ctx)
    np.testing.assert_array_equal(gen.get_twist_scale_output_port().Eval(ctx), np.ones(6))
    np.testing.assert_array_equal(gen.get_limiting_joint_output_port().Eval(ctx), -np.ones(6))


def test_limit_joints_off_in_the_config_reaches_the_clamp(plant, q0):
    """With a config whose limit_joints is False (the paper's method alone) the elbow runs to its
    limit and is clamped there; the scale port stays at 1."""
    config = RmcConfig()
    config.limit_joints = False          # also works before the scenario declares the field
    gen_off = RmcMotionGenerator(config, q0, PERIOD)
    assert gen_off.rmc.limit_joints is False
    ctx, _ = _context(gen_off, _stretch_right_arm(plant, q0))
    _simulate(gen_off, ctx, 0.5)
    assert gen_off.get_q_ref_output_port().Eval(ctx)[JOINT_NAMES.index("r_elbow")] == 0.0
    np.testing.assert_array_equal(gen_off.get_twist_scale_output_port().Eval(ctx), np.ones(6))


def test_reference_kinematics_port_holds_the_poses(gen, plant, q0):
    """The abstract port: the waist, head, hand and sole poses of the reference model at the
    state's q, and the same com / sole_poses / zmp as the vector ports."""
    rng = np.random.default_rng(5)
    ctx, com0 = _context(gen, rng.uniform(-0.1, 0.1, 36), None, (1.0, 0.0))
    _simulate(gen, ctx, 0.05)
    kin = gen.get_reference_kinematics_output_port().Eval(ctx)
    assert isinstance(kin, ReferenceKinematics)
    q = gen.reference_positions(ctx)
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)

    def same(X, Y):
        assert isinstance(X, RigidTransform)
        np.testing.assert_allclose(X.GetAsMatrix4(), Y.GetAsMatrix4(), atol=1e-12)

    same(kin.X_WB, plant.GetBodyByName("waist").EvalPoseInWorld(pc))
    np.testing.assert_allclose(kin.X_WB.translation(), q[4:7], atol=1e-12)
    same(kin.X_WHead, plant.GetBodyByName("head").EvalPoseInWorld(pc))
    for side, s in (("left", "l"), ("right", "r")):
        same(kin.X_WHands[side], plant.GetFrameByName(f"{s}_hand").CalcPoseInWorld(pc))
        same(kin.X_WSoles[side], plant.GetFrameByName(f"{s}_sole").CalcPoseInWorld(pc))
    np.testing.assert_array_equal(kin.com, gen.get_com_ref_output_port().Eval(ctx))
    np.testing.assert_array_equal(kin.sole_poses, gen.get_sole_poses_ref_output_port().Eval(ctx))
    np.testing.assert_array_equal(kin.zmp, gen.get_zmp_ref_output_port().Eval(ctx))
    np.testing.assert_allclose(kin.X_WSoles["right"].translation(), kin.sole_poses[4:7], atol=1e-15)
    # State only: a new input does not change it until the next tick.
    gen.get_target_twists_input_port().FixValue(ctx, np.zeros(36))
    np.testing.assert_array_equal(gen.get_reference_kinematics_output_port().Eval(ctx).X_WHands["right"].translation(),
                                  kin.X_WHands["right"].translation())


def test_a_reanchor_resets_the_twist_scales(gen, plant, q0):
    ctx, com0 = _context(gen, _stretch_right_arm(plant, q0))
    _simulate(gen, ctx, 0.5)
    assert gen.get_twist_scale_output_port().Eval(ctx)[TARGETS.index("right_hand")] < 1.0
    request = np.zeros(41)
    request[0], request[1:38], request[38:] = 1.0, q0, com0
    gen.get_reanchor_input_port().FixValue(ctx, request)
    _tick(gen, ctx)
    np.testing.assert_array_equal(gen.get_twist_scale_output_port().Eval(ctx), np.ones(6))
    np.testing.assert_array_equal(gen.get_limiting_joint_output_port().Eval(ctx), -np.ones(6))
