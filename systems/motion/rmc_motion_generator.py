"""RmcMotionGenerator: the Resolved Momentum Control motion generator as a LeafSystem.

A thin wrapper of :class:`systems.motion.rmc.ResolvedMomentumControl` (the math, tested
without a diagram): every ``period`` it reads the ports, solves eqs. (2), (3), (5) on its
own reference model and integrates that model's configuration one step.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem, ValueProducer

from models.robot_description import HUMANOID, RobotDescription
from systems.stepping.capture_step import ReanchorRequest
from systems.humanoid_model import make_reference_plant
from systems.scalar import any_nonzero, norm
from systems.operator.joystick import NUM_TARGETS, TARGETS, TWIST_SIZE
from systems.motion.rmc import GRAVITY, ResolvedMomentumControl, zmp_from_momentum
from systems.sole_poses import SolePoses

_SIDES = ("left", "right")


def _poses() -> dict:
    return {side: RigidTransform() for side in _SIDES}


@dataclass
class ReferenceKinematics:
    """Kinematics of the reference model at the state's q (W, SI units).

    ``com`` (3, m); ``waist_rpy`` (3, rad); ``sole_poses`` (8): [x, y, z (m), yaw (rad)]
    of the left, then the right sole; ``zmp`` (2, m); ``X_WB``: the base body's (waist's)
    pose; ``X_WHead``: the robot's head frame's pose; ``X_WHands``, ``X_WSoles``:
    ``{"left", "right"}`` -> the hand and sole frames' poses (RigidTransform in W).
    """
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    waist_rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))
    sole_poses: np.ndarray = field(default_factory=lambda: np.zeros(8))
    zmp: np.ndarray = field(default_factory=lambda: np.zeros(2))
    X_WB: RigidTransform = field(default_factory=RigidTransform)
    X_WHead: RigidTransform = field(default_factory=RigidTransform)
    X_WHands: dict = field(default_factory=_poses)
    X_WSoles: dict = field(default_factory=_poses)


class RmcMotionGenerator(LeafSystem):
    """Resolved Momentum Control (the paper's eqs. 2, 3, 5) on a reference humanoid model.

    Control law, every ``period`` s (discrete update at t = 0, period, 2 period, ...):
    ``P_ref = m k (r_ref - r_c)`` and ``L_ref`` (config) give ``h_ref = [L_ref; P_ref]``;
    eq. (3) gives the base twist ``V_B`` that reproduces the selected components
    ``S h_ref`` with every limb following its target twist through eq. (2),
    ``theta_dot_i = J_i^# (V_i_ref - X_i V_B)``; the reference configuration integrates
    ``v = [V_B; theta_dot]`` one step. Support feet get a zero twist whatever the
    command; the ``torso`` twist is V_B_ref (null-space term). With ``limit_joints`` (the
    config's, default on) each target's twist is scaled by ``alpha_t`` in [0, 1] so that
    every joint rate stays in its window: up to the velocity limit, and falling to zero
    at ``joint_margin`` inside each position limit over the last ``joint_band``. The
    clamp to the position limits after the step is then only the last resort (when the
    momentum term alone drives a joint there).
    It computes on its own reference model, never on the measured state. See
    ``systems/motion/rmc.py`` for conventions, the damped inverse and the CMM.

    Parameters: ``config`` has fields ``k`` (1/s), ``selection`` (names among Px Py Pz Lx
    Ly Lz), ``L_ref`` (3, N m s), ``damping`` (m), and optionally ``rotation_weight``,
    ``idle_hands``, ``limit_joints``, ``joint_margin`` (rad), ``joint_band`` (rad) and
    ``joint_speed_fraction``, e.g. ``diagrams.scenario.RmcConfig``;
    ``q0`` (n + 7): initial generalized positions of the reference model
    [qw qx qy qz, x y z, n joints]; ``period`` (s); ``robot``: the robot description
    whose model is the reference (default the project's model; n = ``robot.num_joints``,
    30 for it).

    Discrete state: ``q`` (n + 7, the reference positions after the last tick), ``v`` (n + 6,
    the generalized velocities realized by the last tick, [w_B; v_B; joint rates]; zero
    before the first), ``momentum`` (6: [L; P] realized by the last tick), ``momentum_rate``
    (3: Pdot, the backward difference of P over the last tick, kg m/s^2), ``twist_scale`` (6),
    ``limiting_joint`` (6) and ``momentum_at_limit`` (1) of the last tick; the ports of those
    names are that state.

    Input ports:
      - ``target_twists`` (36): target-point twists [w (rad/s); v (m/s)] in W, in
        ``systems.operator.joystick.TARGETS`` order (head, right_hand, left_hand, torso,
        right_foot, left_foot). The head uses its angular part only.
      - ``r_ref`` (3, m): CoM reference in W.
      - ``support_feet`` (2): [left, right], 1.0 = support foot (held still), 0.0 = free
        (values > 0.5 count as support).
      - ``reanchor`` (``ReanchorRequest.size_for(n + 7)``, optional): a
        ``capture_step.ReanchorRequest`` (count, q, CoM), the stabilizer's capture step
        stance; when the count goes up, the tick adopts q as the reference
        configuration (velocities and momentum zero) instead of integrating.
    Output ports (all from the state; kinematics from one cache entry):
      - ``q_ref`` (n, rad): joint positions in ``robot.joint_names`` (actuator) order.
      - ``v_ref`` (n, rad/s): joint rates of the last tick.
      - ``desired_state`` (2 n): [q_ref; v_ref], for MultibodyPlant's desired-state port.
      - ``base_pose_ref`` (7): waist pose [qw qx qy qz (unit quaternion), x y z (m)] in W.
      - ``waist_rpy_ref`` (3, rad): waist roll, pitch, yaw.
      - ``com_ref`` (3, m): the reference model's CoM.
      - ``zmp_ref`` (2, m): ZMP on the ground z = 0 from the reference momentum rate,
        ``p_zmp = p_c,xy - z_c Pdot_xy / (Pdot_z + m g)``, neglecting the rate of angular
        momentum about the CoM (exact for L_dot = 0; Pdot from the last two ticks);
        at rest it is the CoM's ground projection.
      - ``momentum_ref`` (6): [L (N m s, about the CoM); P (kg m/s)] realized by the
        last tick on the reference model (= the solved one unless a joint was clamped).
      - ``sole_poses_ref`` (8, a ``SolePoses``): [x, y, z (m), yaw (rad)] of the left, then the right sole.
      - ``twist_scale`` (6): the last tick's scale alpha_t in [0, 1] of each target's
        twist, in TARGETS order (head, right_hand, left_hand, torso, right_foot,
        left_foot); 1 = unlimited (also before the first tick and after a reanchor).
      - ``limiting_joint`` (6): for each target, the index into
        ``robot.joint_names`` of the joint that set its scale; -1 if none.
      - ``momentum_at_limit`` (1): 1.0 when the last tick's momentum term (eq. 5's CoM
        motion, with every operator twist scaled away) still drove a joint past its rate
        window or into its position limit; the supervisor then holds the CoM shift
        (always 0.0 with ``limit_joints`` off: the paper's solve has no joint windows).
      - ``reference_kinematics`` (abstract, :class:`ReferenceKinematics`): com, waist_rpy,
        sole_poses, zmp as above, and the poses X_WB (waist), X_WHead (head body),
        X_WHands and X_WSoles (``{"left", "right"}`` -> RigidTransform in W). Read-only:
        the object is shared with the cache.
    """

    def __init__(self, config, q0, period: float = 0.005, *, ground_height: float = 0.0,
                 robot: RobotDescription = HUMANOID):
        super().__init__()
        if not (period > 0 and np.isfinite(period)):
            raise ValueError(f"period: must be a positive time in s, got {period!r}")
        self._period = float(period)
        self._ground_height = float(ground_height)
        self._robot = robot
        plant = make_reference_plant(robot)
        self._plant = plant
        self._rmc = ResolvedMomentumControl.from_config(plant, config, robot=robot)
        nq, nv = plant.num_positions(), plant.num_velocities()
        q0 = np.asarray(q0, dtype=float).reshape(-1)
        if q0.shape != (nq,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0: expected {nq} finite generalized positions, got shape {q0.shape}")
        q0 = q0.copy()
        q0[:4] /= np.linalg.norm(q0[:4])
        self._q0 = q0
        self._out_context = plant.CreateDefaultContext()
        self._soles = [plant.GetFrameByName(robot.sole_frames[s]) for s in _SIDES]
        self._hands = [plant.GetFrameByName(robot.hand_frames[s]) for s in _SIDES]
        self._base_frame = plant.GetBodyByName(robot.base_body).body_frame()
        self._head_frame = plant.GetFrameByName(robot.head_frame)
        self._mass = plant.CalcTotalMass(self._out_context)

        self._q_state = self.DeclareDiscreteState(q0)
        self._v_state = self.DeclareDiscreteState(nv)
        self._momentum_state = self.DeclareDiscreteState(6)       # [L; P] realized (N m s; N s)
        self._momentum_rate_state = self.DeclareDiscreteState(3)  # dP/dt (N), its finite difference
        self._reanchor_count = self.DeclareDiscreteState(1)
        self._twist_scale_state = self.DeclareDiscreteState(np.ones(NUM_TARGETS))
        self._limiting_joint_state = self.DeclareDiscreteState(np.full(NUM_TARGETS, -1.0))
        self._momentum_at_limit_state = self.DeclareDiscreteState(1)
        self._joint_index = {name: float(i) for i, name in enumerate(robot.joint_names)}
        self._joint_index[""] = -1.0
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._period, offset_sec=0.0, update=self._update)

        self._target_twists_port = self.DeclareVectorInputPort("target_twists", TWIST_SIZE)
        self._r_ref_port = self.DeclareVectorInputPort("r_ref", 3)
        self._support_feet_port = self.DeclareVectorInputPort("support_feet", 2)
        self._reanchor_port = self.DeclareVectorInputPort("reanchor", ReanchorRequest.size_for(nq))

        self._kinematics_cache = self.DeclareCacheEntry(
            description="reference kinematics",
            value_producer=ValueProducer(allocate=AbstractValue.Make(ReferenceKinematics()).Clone,
                                         calc=self._calc_kinematics),
            prerequisites_of_calc={self.xd_ticket()})

        nj = robot.num_joints
        self._q_ref_port = self.DeclareVectorOutputPort(
            "q_ref", nj, lambda c, o: o.SetFromVector(self._q(c)[7:]), prerequisites_of_calc={self.xd_ticket()})
        self._v_ref_port = self.DeclareVectorOutputPort(
            "v_ref", nj, lambda c, o: o.SetFromVector(self._v(c)[6:]), prerequisites_of_calc={self.xd_ticket()})
        self._desired_state_port = self.DeclareVectorOutputPort(
            "desired_state", 2 * nj, self._calc_desired_state, prerequisites_of_calc={self.xd_ticket()})
        self._base_pose_ref_port = self.DeclareVectorOutputPort(
            "base_pose_ref", 7, lambda c, o: o.SetFromVector(self._q(c)[:7]),
            prerequisites_of_calc={self.xd_ticket()})
        self._waist_rpy_ref_port = self.DeclareVectorOutputPort(
            "waist_rpy_ref", 3, lambda c, o: o.SetFromVector(self._kin(c).waist_rpy),
            prerequisites_of_calc={self.xd_ticket()})
        self._com_ref_port = self.DeclareVectorOutputPort(
            "com_ref", 3, lambda c, o: o.SetFromVector(self._kin(c).com), prerequisites_of_calc={self.xd_ticket()})
        self._zmp_ref_port = self.DeclareVectorOutputPort(
            "zmp_ref", 2, lambda c, o: o.SetFromVector(self._kin(c).zmp), prerequisites_of_calc={self.xd_ticket()})
        self._momentum_ref_port = self.DeclareStateOutputPort("momentum_ref", self._momentum_state)
        self._sole_poses_ref_port = self.DeclareVectorOutputPort(
            "sole_poses_ref", 8, lambda c, o: o.SetFromVector(self._kin(c).sole_poses),
            prerequisites_of_calc={self.xd_ticket()})
        self._twist_scale_port = self.DeclareStateOutputPort("twist_scale", self._twist_scale_state)
        self._limiting_joint_port = self.DeclareStateOutputPort("limiting_joint", self._limiting_joint_state)
        self._momentum_at_limit_port = self.DeclareStateOutputPort("momentum_at_limit",
                                                                   self._momentum_at_limit_state)
        self._reference_kinematics_port = self.DeclareAbstractOutputPort(
            "reference_kinematics", AbstractValue.Make(ReferenceKinematics()).Clone,
            lambda c, o: o.set_value(self._kin(c)), prerequisites_of_calc={self.xd_ticket()})

    # -- the tick ------------------------------------------------------------

    def _update(self, context, discrete_state) -> None:
        if self._reanchor_port.HasValue(context):
            request = ReanchorRequest.from_vector(self._reanchor_port.Eval(context))
            if request.count > context.get_discrete_state(self._reanchor_count).get_value()[0]:
                q = request.q.copy()
                q[:4] /= norm(q[:4])
                discrete_state.get_mutable_vector(self._q_state).SetFromVector(q)
                discrete_state.get_mutable_vector(self._v_state).SetZero()
                discrete_state.get_mutable_vector(self._momentum_state).SetZero()
                discrete_state.get_mutable_vector(self._momentum_rate_state).SetZero()
                discrete_state.get_mutable_vector(self._reanchor_count).SetFromVector([float(request.count)])
                discrete_state.get_mutable_vector(self._twist_scale_state).SetFromVector(np.ones(NUM_TARGETS))
                discrete_state.get_mutable_vector(self._limiting_joint_state).SetFromVector(
                    np.full(NUM_TARGETS, -1.0))
                return
        q = context.get_discrete_state(self._q_state).get_value()
        twists = self._target_twists_port.Eval(context)
        r_ref = self._r_ref_port.Eval(context)
        feet = self._support_feet_port.Eval(context)
        q_next, sol = self._rmc.step(q, twists, r_ref, feet[0] > 0.5, feet[1] > 0.5, self._period)
        P_prev = context.get_discrete_state(self._momentum_state).get_value()[3:6]
        discrete_state.get_mutable_vector(self._q_state).SetFromVector(q_next)
        discrete_state.get_mutable_vector(self._v_state).SetFromVector(sol.v_realized)
        discrete_state.set_value(self._momentum_state, sol.h_realized)
        discrete_state.set_value(self._momentum_rate_state, (sol.h_realized[3:] - P_prev) / self._period)
        scale, joint = sol.twist_scale, sol.limiting_joint
        index = self._joint_index
        discrete_state.get_mutable_vector(self._twist_scale_state).SetFromVector(
            np.array([scale[t] for t in TARGETS]))
        discrete_state.get_mutable_vector(self._limiting_joint_state).SetFromVector(
            np.array([index[joint[t]] for t in TARGETS]))
        rates = sol.v[6:]
        at_wall = self._rmc.limit_joints and (any_nonzero(sol.at_limit) or (
            sol.rate_upper is not None
            and bool(np.any((rates > sol.rate_upper + 1e-9) | (rates < sol.rate_lower - 1e-9)))))
        discrete_state.get_mutable_vector(self._momentum_at_limit_state).SetFromVector([float(at_wall)])

    # -- outputs -------------------------------------------------------------

    def _q(self, context) -> np.ndarray:
        return context.get_discrete_state(self._q_state).get_value()

    def _v(self, context) -> np.ndarray:
        return context.get_discrete_state(self._v_state).get_value()

    def _kin(self, context) -> ReferenceKinematics:
        return self._kinematics_cache.Eval(context)

    def _calc_desired_state(self, context, output) -> None:
        n = self._robot.num_joints
        x = np.empty(2 * n)
        x[:n] = self._q(context)[7:]
        x[n:] = self._v(context)[6:]
        output.SetFromVector(x)

    def _calc_kinematics(self, context, value) -> None:
        q = self._q(context)
        plant, pc = self._plant, self._out_context
        plant.SetPositions(pc, q)
        out = ReferenceKinematics()
        out.com = plant.CalcCenterOfMassPositionInWorld(pc)
        out.waist_rpy = RollPitchYaw(Quaternion(q[:4] / norm(q[:4]))).vector()
        for side, frame in zip(_SIDES, self._soles):
            out.X_WSoles[side] = frame.CalcPoseInWorld(pc)
        X_L, X_R = out.X_WSoles["left"], out.X_WSoles["right"]
        out.sole_poses = SolePoses(
            left_position=X_L.translation(), left_yaw=RollPitchYaw(X_L.rotation()).yaw_angle(),
            right_position=X_R.translation(), right_yaw=RollPitchYaw(X_R.rotation()).yaw_angle()).to_vector()
        for side, frame in zip(_SIDES, self._hands):
            out.X_WHands[side] = frame.CalcPoseInWorld(pc)
        out.X_WB = self._base_frame.CalcPoseInWorld(pc)
        out.X_WHead = self._head_frame.CalcPoseInWorld(pc)
        P_dot = context.get_discrete_state(self._momentum_rate_state).get_value()
        out.zmp = zmp_from_momentum(out.com, P_dot, self._mass, self._ground_height, GRAVITY)
        value.set_value(out)

    # -- accessors -----------------------------------------------------------

    def get_target_twists_input_port(self):
        return self._target_twists_port

    def get_r_ref_input_port(self):
        return self._r_ref_port

    def get_support_feet_input_port(self):
        return self._support_feet_port

    def get_reanchor_input_port(self):
        return self._reanchor_port

    def get_q_ref_output_port(self):
        return self._q_ref_port

    def get_v_ref_output_port(self):
        return self._v_ref_port

    def get_desired_state_output_port(self):
        return self._desired_state_port

    def get_base_pose_ref_output_port(self):
        return self._base_pose_ref_port

    def get_waist_rpy_ref_output_port(self):
        return self._waist_rpy_ref_port

    def get_com_ref_output_port(self):
        return self._com_ref_port

    def get_zmp_ref_output_port(self):
        return self._zmp_ref_port

    def get_momentum_ref_output_port(self):
        return self._momentum_ref_port

    def get_sole_poses_ref_output_port(self):
        return self._sole_poses_ref_port

    def get_twist_scale_output_port(self):
        return self._twist_scale_port

    def get_limiting_joint_output_port(self):
        return self._limiting_joint_port

    def get_reference_kinematics_output_port(self):
        return self._reference_kinematics_port

    @property
    def rmc(self) -> ResolvedMomentumControl:
        """The math object (its reference plant and context)."""
        return self._rmc

    @property
    def reference_plant(self) -> MultibodyPlant:
        return self._plant

    @property
    def robot(self) -> RobotDescription:
        """The robot description whose model is the reference."""
        return self._robot

    @property
    def period(self) -> float:
        return self._period

    @property
    def q0(self) -> np.ndarray:
        return self._q0.copy()

    def reference_positions(self, context) -> np.ndarray:
        """The reference model's full generalized positions (n + 7) in this system's ``context``."""
        return self._q(context).copy()
