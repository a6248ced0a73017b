"""Stabilizer: the reflex controller between the motion generator and the PD actuators."""
from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RotationMatrix
from pydrake.systems.framework import LeafSystem, ValueProducer

from models.robot_description import HUMANOID, RobotDescription
from systems.stepping import capture_step
from systems.stepping.capture_step import CaptureStepState
from systems.humanoid_model import joint_position_limits, joint_velocity_limits, make_reference_plant
from systems.balance.leg_solver import make_leg_solver
from systems.scalar import clip, norm
from systems.sensing.foot_sensors import Measurement
from systems.balance.stabilizer_laws import (SIDES, ModifiedPoses, ReferencePoses, StabilizerGains, StabilizerInputs,
                                     StabilizerState, dcm_push_active, dcm_zmp_target, limit_joints, modified_poses,
                                     step)
from systems.stepping.step_reflex import StepCommand, StepPlan, StepReflex

#: the ``dcm_feedback`` output: law 4's DCM feedback off, after a capture step, after a push ridden out
DCM_OFF, DCM_AFTER_STEP, DCM_AFTER_PUSH = 0.0, 1.0, 2.0


class Stabilizer(LeafSystem):
    """Body inclination, ZMP and foot adjustment control (``systems/balance/stabilizer_laws.py``
    has every law, with units and clamps).

    Every ``period`` s a periodic discrete update reads the ports, steps the laws, and
    turns the modified waist and sole poses into leg joint commands with the legs'
    inverse kinematics (``systems/balance/leg_solver.py``: the closed form if ``robot`` has one),
    on its own copy of the reference model of ``robot`` (a robot description, default
    the project's model); the output copies the state. Arms, chest, neck and hands pass
    through unchanged. Below, ``n`` is ``robot.num_joints`` (30 for the project's model).

    Capture step (law 5, beyond the paper): a ``StepReflexSystem``
    (``systems/stepping/step_reflex_system.py``) on the optional ``step_plan`` and ``step_command``
    ports; unconnected, the Stabilizer runs the laws alone. Both are evaluated within
    this tick: the plan before the laws, the command on the laws' modified poses (the
    ``modified_poses`` output, which the step reflex reads). Once the step's planned path
    is at rest, the soles' CoPs in double support add up to the ZMP that drives the
    measured capture point onto that path's ZMP (``dcm.enabled``, law 4's DCM feedback,
    ``stabilizer_laws.dcm_zmp_target``); after a push ridden out in double support, onto
    the reference ZMP (``dcm.push``, ``stabilizer_laws.dcm_push_active``, its latch in the
    ``dcm_feedback`` state).

    One tick (:meth:`_update`), in order:

    1. the reference model's soles at ``q_ref`` (forward kinematics) and the inputs;
    2. the step plan: its support feet and soles, once landed its ZMP reference;
    3. law 4's DCM feedback target (:meth:`_dcm_feedback`);
    4. laws 1-4 (``stabilizer_laws.step``) and the modified waist and soles;
    5. the step command's waist and soles in their place;
    6. the legs' IK, the landing leg's yield (for a crossed leg after law 6's rate limit), law 6's joint limits;
    7. the velocity command (the swing leg's feed-forward).

    Steps 1-4 are a cache entry, shared by the ``modified_poses`` output and the update.

    Every joint command, arms included, stays within its joint's declared position limits
    and moves at most ``joints.speed_fraction`` of its declared velocity limit per second
    (law 6, read from the reference model).

    The velocity half of ``desired_state`` is the generator's ``v_ref``, except for the
    leg the step command names (``feedforward_side``: the swing leg of a capture step with
    ``swing_feedforward``, on by default), which gets its command's own velocity,
    (q_cmd - q_prev) / dt. During a step ``v_ref`` is about zero while the swing leg's
    command moves at up to 6 rad/s, so without it the plant's PD, kp (q_cmd - q) +
    kd (v_cmd - v), pulls the leg toward rest and it lags its command by kd / kp (50 ms
    with the default leg gains): the foot rises less than planned and touches down early
    and short, and the robot falls. With it the foot follows its path.

    Input ports:
      - ``q_ref`` (n, rad), ``v_ref`` (n, rad/s): the motion generator's joints.
      - ``base_pose_ref`` (7): reference waist pose [qw qx qy qz x y z] (m).
      - ``waist_rpy_ref`` (3, rad): reference waist attitude.
      - ``zmp_ref`` (2, m): reference ZMP in W.
      - ``support_feet`` (2): [left, right], 1.0 = support.
      - ``measurement`` (abstract ``foot_sensors.Measurement``): each sole's wrench
        [torque (N m); force (N)] about its origin (W axes), the measured ZMP (m, NaN when
        unloaded), the IMU's waist attitude (rad) and rate (rad/s), the waist origin (m)
        and the CoM (m, m/s; law 4's DCM feedback).
      - ``joint_positions`` (n, rad, optional): the measured joints; without it the
        landing leg does not yield.
      - ``step_plan`` (abstract ``StepPlan``, optional): the step reflex's plan.
      - ``step_command`` (abstract ``StepCommand``, optional): the step reflex's commands.
    Output ports:
      - ``desired_state`` (2 n): [q_cmd; v_cmd] for the plant's PD actuators.
      - ``stabilizer_state`` (13): the laws' integrators (see StabilizerState.to_vector).
      - ``zmp_reference`` (2, m): the ZMP reference the ZMP control regulates to, in W:
        ``zmp_ref``, after a capture step's touchdown the step's.
      - ``dcm_feedback`` (1): law 4's DCM feedback this tick, ``DCM_OFF`` (0),
        ``DCM_AFTER_STEP`` (1) or ``DCM_AFTER_PUSH`` (2): its ZMP target is set (the
        soles follow it while both are loaded and the ZMP is inside the polygon).
      - ``modified_poses`` (abstract ``ModifiedPoses``): this tick's laws' waist and soles
        (W), before the step command.
    """

    def __init__(self, gains: StabilizerGains, q0: np.ndarray, period: float = 0.005, *,
                 robot: RobotDescription = HUMANOID):
        super().__init__()
        gains.validate()
        self._gains = gains
        self._robot = robot
        self._period = float(period)
        self._plant = make_reference_plant(robot)
        self._plant_context = self._plant.CreateDefaultContext()
        self._soles = {s: self._plant.GetFrameByName(robot.sole_frames[s]) for s in SIDES}
        self._legs = make_leg_solver(self._plant, robot)
        self._leg_slices = {s: robot.limb_slice(f"{s}_leg") for s in SIDES}
        self._max_joint_rate = gains.joints.speed_fraction * joint_velocity_limits(self._plant)
        self._q_lower, self._q_upper = joint_position_limits(self._plant)

        n = robot.num_joints
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (robot.num_positions,):
            raise ValueError(f"q0: expected {robot.num_positions} generalized positions of {robot.name}, "
                             f"got shape {q0.shape}")
        self._ports = {}
        for name, size in (("q_ref", n), ("v_ref", n), ("base_pose_ref", 7), ("waist_rpy_ref", 3),
                           ("zmp_ref", 2), ("support_feet", 2)):
            self._ports[name] = self.DeclareVectorInputPort(name, size)
        self._measurement_port = self.DeclareAbstractInputPort("measurement", AbstractValue.Make(Measurement()))
        # optional: without it the landing leg does not yield
        self._joint_positions_port = self.DeclareVectorInputPort("joint_positions", n)
        self._step_plan_port = self.DeclareAbstractInputPort("step_plan", AbstractValue.Make(StepPlan()))
        self._step_command_port = self.DeclareAbstractInputPort("step_command", AbstractValue.Make(StepCommand()))
        self._laws_state = self.DeclareDiscreteState(StabilizerState().to_vector())
        self._plant.SetPositions(self._plant_context, q0)
        self._zmp_reference_state = self.DeclareDiscreteState(
            self._plant.CalcCenterOfMassPositionInWorld(self._plant_context)[:2])
        self._command_state = self.DeclareDiscreteState(np.r_[q0[7:], np.zeros(n)])
        #: law 4's DCM feedback this tick: DCM_OFF, DCM_AFTER_STEP or DCM_AFTER_PUSH (the latch)
        self._dcm_state = self.DeclareDiscreteState(np.zeros(1))
        # step 1 of the tick: the reference model's poses, which depend on q_ref alone
        self._reference_cache = self.DeclareCacheEntry(
            description="reference poses",
            value_producer=ValueProducer(allocate=AbstractValue.Make(ReferencePoses()).Clone,
                                         calc=self._calc_reference),
            prerequisites_of_calc={self.input_port_ticket(self._ports[name].get_index())
                                   for name in ("q_ref", "base_pose_ref")})
        # steps 1-4: everything but the step command and the measured joints
        laws_prerequisites = {self.input_port_ticket(p.get_index()) for p in self._ports.values()}
        laws_prerequisites |= {self.input_port_ticket(self._measurement_port.get_index()),
                               self.input_port_ticket(self._step_plan_port.get_index()), self.xd_ticket()}
        self._laws_cache = self.DeclareCacheEntry(
            description="laws tick",
            value_producer=ValueProducer(allocate=AbstractValue.Make(_LawsTick()).Clone, calc=self._calc_laws),
            prerequisites_of_calc=laws_prerequisites)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._period, offset_sec=0.0, update=self._update)
        self._desired_state_port = self.DeclareStateOutputPort("desired_state", self._command_state)
        self._stabilizer_state_port = self.DeclareStateOutputPort("stabilizer_state", self._laws_state)
        self._zmp_reference_port = self.DeclareStateOutputPort("zmp_reference", self._zmp_reference_state)
        self._dcm_feedback_port = self.DeclareStateOutputPort("dcm_feedback", self._dcm_state)
        self._reference_poses_port = self.DeclareAbstractOutputPort(
            "reference_poses", lambda: AbstractValue.Make(ReferencePoses()),
            lambda context, output: output.set_value(self._reference_cache.Eval(context)),
            prerequisites_of_calc={self._reference_cache.ticket()})
        self._modified_poses_port = self.DeclareAbstractOutputPort(
            "modified_poses", lambda: AbstractValue.Make(ModifiedPoses()),
            lambda context, output: output.set_value(self._laws_cache.Eval(context).poses),
            prerequisites_of_calc={self._laws_cache.ticket()})

    def get_desired_state_output_port(self):
        return self._desired_state_port

    def get_stabilizer_state_output_port(self):
        return self._stabilizer_state_port

    def get_zmp_reference_output_port(self):
        return self._zmp_reference_port

    def get_dcm_feedback_output_port(self):
        return self._dcm_feedback_port

    def get_reference_poses_output_port(self):
        return self._reference_poses_port

    def get_modified_poses_output_port(self):
        return self._modified_poses_port

    def get_step_plan_input_port(self):
        return self._step_plan_port

    def get_step_command_input_port(self):
        return self._step_command_port

    @property
    def gains(self) -> StabilizerGains:
        return self._gains

    @property
    def robot(self) -> RobotDescription:
        """The robot description the stabilizer commands."""
        return self._robot

    @property
    def legs(self):
        """The leg solver of its joint commands (``systems/balance/leg_solver.py``)."""
        return self._legs

    def _calc_reference(self, context, value) -> None:
        """Step 1: the reference model at ``q_ref`` (its soles by forward kinematics)."""
        q = np.concatenate((self._ports["base_pose_ref"].Eval(context), self._ports["q_ref"].Eval(context)))
        q[:4] /= norm(q[:4])
        self._plant.SetPositions(self._plant_context, q)
        X = {s: self._soles[s].CalcPoseInWorld(self._plant_context) for s in SIDES}
        value.set_value(ReferencePoses(q=q, R_WB=RotationMatrix(Quaternion(q[:4])).matrix(),
                                       p_WS={s: X[s].translation() for s in SIDES},
                                       R_WS={s: X[s].rotation().matrix() for s in SIDES}))

    def _calc_laws(self, context, value) -> None:
        """Steps 1-4 of the tick into the cache: the inputs, the laws' new state, the DCM
        feedback and the modified poses."""
        u = {name: port.Eval(context) for name, port in self._ports.items()}
        u.update(self._measurement_port.Eval(context).port_values())
        # 1. the reference model's soles
        reference = self._reference_cache.Eval(context)
        q, R_WB = reference.q, reference.R_WB
        inputs = StabilizerInputs(
            zmp_ref=u["zmp_ref"], waist_rpy_ref=u["waist_rpy_ref"],
            support={"left": u["support_feet"][0] > 0.5, "right": u["support_feet"][1] > 0.5},
            wrench={"left": u["wrench_l"], "right": u["wrench_r"]}, zmp=u["zmp"],
            waist_rpy=u["waist_rpy"], waist_rate=u["waist_angular_velocity"],
            R_WS=dict(reference.R_WS), p_WS=dict(reference.p_WS))
        state = StabilizerState.from_vector(context.get_discrete_state(self._laws_state).get_value())
        # 2. the step plan: support feet, soles, the ZMP reference once landed
        plan = self._step_plan_port.Eval(context) if self._step_plan_port.HasValue(context) else _IDLE_PLAN
        if plan.support is not None:
            inputs.support = dict(plan.support)
            inputs.p_WS, inputs.R_WS = dict(plan.p_WS), dict(plan.R_WS)
        if plan.zmp_ref is not None:
            inputs.zmp_ref = plan.zmp_ref
        inputs.hold_zmp = plan.hold_zmp
        # 3. law 4's DCM feedback target
        dcm = self._dcm_feedback(context, plan.state, inputs, u)
        # 4. laws 1-4 and the modified poses
        new = step(self._gains, state, inputs, self._period, self._robot)
        p_B, R_B, soles = modified_poses(new, q[4:7], R_WB, inputs.p_WS, inputs.R_WS, self._legs.ankle_height)
        value.set_value(_LawsTick(u=u, inputs=inputs, new=new, dcm=dcm, poses=ModifiedPoses(p_B, R_B, soles)))

    def _update(self, context, discrete_state) -> None:
        tick = self._laws_cache.Eval(context)
        u, poses = tick.u, tick.poses
        # 5. the step command's waist and soles
        command = self._step_command_port.Eval(context) if self._step_command_port.HasValue(context) else None
        p_B, soles = (command.p_B, command.soles) if command is not None else (poses.p_B, poses.soles)
        # 6. leg IK, the landing leg's yield, joint limits
        q_cmd = u["q_ref"].copy()
        for s in SIDES:
            q_cmd[self._leg_slices[s]] = self._legs.solve(s, p_B, poses.R_B, *soles[s])
        yielding = (command is not None and command.yield_fraction > 0.0
                    and self._joint_positions_port.HasValue(context))
        if yielding and not command.yield_at_once:
            self._yield(context, command, q_cmd)
        q_previous = context.get_discrete_state(self._command_state).get_value()[:self._robot.num_joints]
        if self._gains.joints.enabled:
            q_cmd = limit_joints(q_previous, q_cmd, self._q_lower, self._q_upper, self._max_joint_rate,
                                 self._period)
        if yielding and command.yield_at_once:
            leg = self._yield(context, command, q_cmd)
            if self._gains.joints.enabled:
                q_cmd[leg] = clip(q_cmd[leg], self._q_lower[leg], self._q_upper[leg])
        discrete_state.get_mutable_value(self._laws_state)[:] = tick.new.to_vector()
        discrete_state.get_mutable_value(self._dcm_state)[:] = tick.dcm
        zmp_reference = command.zmp_reference if command is not None else None
        discrete_state.get_mutable_value(self._zmp_reference_state)[:] = (
            tick.inputs.zmp_ref if zmp_reference is None else zmp_reference)
        # 7. the velocity command
        v_cmd = u["v_ref"].copy()
        if command is not None and command.feedforward_side is not None:
            leg = self._leg_slices[command.feedforward_side]
            v_cmd[leg] = (q_cmd[leg] - q_previous[leg]) / self._period
        discrete_state.get_mutable_value(self._command_state)[:] = np.concatenate((q_cmd, v_cmd))

    def _yield(self, context, command: StepCommand, q_cmd: np.ndarray) -> slice:
        """The landing leg's yield, in place on ``q_cmd``; returns the leg's slice."""
        leg = self._leg_slices[command.yield_side]
        q_cmd[leg] = capture_step.yielded(q_cmd[leg], self._joint_positions_port.Eval(context)[leg],
                                          command.yield_fraction)
        return leg

    def _dcm_feedback(self, context, step_state: CaptureStepState, inputs: StabilizerInputs, u: dict) -> float:
        """Law 4's DCM feedback this tick (``DCM_OFF``, ``DCM_AFTER_STEP``, ``DCM_AFTER_PUSH``);
        unless off, sets ``inputs.zmp_target`` (``stabilizer_laws.dcm_zmp_target``). After a
        capture step once its planned path is at rest (not during a follow-up swing); idle,
        after a push ridden out in double support while ``stabilizer_laws.dcm_push_active``
        (its latch: last tick's answer)."""
        g = self._gains
        if not g.dcm.enabled:
            return DCM_OFF
        if capture_step.landed(step_state):
            if StepReflex.following(step_state) or inputs.hold_zmp:
                return DCM_OFF
            mode, z_ground = DCM_AFTER_STEP, step_state.p_stance[2]
        else:
            supports = [s for s in SIDES if inputs.support[s]]
            if not (g.dcm.push and step_state.phase == capture_step.IDLE and supports):
                return DCM_OFF
            mode, z_ground = DCM_AFTER_PUSH, min(inputs.p_WS[s][2] for s in supports)
        xi, _ = capture_step.capture_point(u["com"], u["com_velocity"], z_ground=z_ground)
        if mode == DCM_AFTER_PUSH and not dcm_push_active(
                context.get_discrete_state(self._dcm_state).get_value()[0] == DCM_AFTER_PUSH, xi, inputs.zmp_ref,
                context.get_discrete_state(self._zmp_reference_state).get_value(), len(supports) == 2,
                self._period, g.dcm.push_on):
            return DCM_OFF
        inputs.zmp_target = dcm_zmp_target(xi, inputs.zmp_ref, g.dcm.k, g.dcm.max_offset)
        return mode


#: the plan of a Stabilizer without a step reflex: idle, the inputs as they are
_IDLE_PLAN = StepPlan()


@dataclasses.dataclass
class _LawsTick:
    """Steps 1-4 of one tick (the Stabilizer's cache entry)."""
    u: dict = dataclasses.field(default_factory=dict)      # the inputs by port name
    inputs: StabilizerInputs | None = None                 # as the laws saw them
    new: StabilizerState = dataclasses.field(default_factory=StabilizerState)  # the laws' new state
    dcm: float = DCM_OFF                                   # law 4's DCM feedback this tick
    poses: ModifiedPoses = dataclasses.field(default_factory=ModifiedPoses)
