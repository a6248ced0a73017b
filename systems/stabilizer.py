"""Stabilizer: the reflex controller between the motion generator and the PD actuators."""
from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.systems.framework import LeafSystem

from models.robot_description import HUMANOID, RobotDescription
from systems import capture_step
from systems.capture_step import CaptureStepState, ReanchorRequest
from systems.humanoid_model import joint_position_limits, joint_velocity_limits, make_reference_plant
from systems.leg_solver import make_leg_solver
from systems.stabilizer_laws import (SIDES, StabilizerGains, StabilizerInputs, StabilizerState, dcm_push_active,
                                     dcm_zmp_target, limit_joints, modified_poses, step)
from systems.sole_poses import SolePoses
from systems.step_reflex import StepReflex

#: the ``dcm_feedback`` output: law 4's DCM feedback off, after a capture step, after a push ridden out
DCM_OFF, DCM_AFTER_STEP, DCM_AFTER_PUSH = 0.0, 1.0, 2.0


class Stabilizer(LeafSystem):
    """Body inclination, ZMP and foot adjustment control (``systems/stabilizer_laws.py``
    has every law, with units and clamps).

    Every ``period`` s a periodic discrete update reads the ports, steps the laws, and
    turns the modified waist and sole poses into leg joint commands with the legs'
    inverse kinematics (``systems/leg_solver.py``: the closed form if ``robot`` has one),
    on its own copy of the reference model of ``robot`` (a robot description, default
    the project's model); the output copies the state. Arms, chest, neck and hands pass
    through unchanged. Below, ``n`` is ``robot.num_joints`` (30 for the project's model).

    Capture step (law 5, beyond the paper): ``systems/step_reflex.py`` (``StepReflex``)
    commands it within this tick, on top of the laws' modified poses; its state is the
    ``capture_step_state`` output. Once the step's planned path is at rest, the soles'
    CoPs in double support add up to the ZMP that drives the measured capture point onto
    that path's ZMP (``dcm.enabled``, law 4's DCM feedback,
    ``stabilizer_laws.dcm_zmp_target``); after a push ridden out in double support, onto
    the reference ZMP (``dcm.push``, ``stabilizer_laws.dcm_push_active``, its latch in the
    ``dcm_feedback`` state).

    One tick (:meth:`_update`), in order:

    1. the reference model's soles at ``q_ref`` (forward kinematics) and the inputs;
    2. the step reflex's phase, support feet and touchdown records (``StepReflex.advance``);
    3. once landed, the landed map and the ZMP reference mapped by it;
    4. law 4's DCM feedback target (:meth:`_dcm_feedback`);
    5. laws 1-4 (``stabilizer_laws.step``) and the modified waist and soles;
    6. the step reflex's swing or landed commands, and its lowered lifted soles;
    7. the legs' analytic IK, the landing leg's yield, law 6's joint limits;
    8. the velocity command (the swing leg's feed-forward).

    Every joint command, arms included, stays within its joint's declared position limits
    and moves at most ``joints.speed_fraction`` of its declared velocity limit per second
    (law 6, read from the reference model).

    The velocity half of ``desired_state`` is the generator's ``v_ref``, except for the
    swing leg of a capture step with ``swing_feedforward`` (on by default), which gets
    its command's own velocity, (q_cmd - q_prev) / dt. During a step ``v_ref`` is about
    zero while the swing leg's command moves at up to 6 rad/s, so without it the plant's
    PD, kp (q_cmd - q) + kd (v_cmd - v), pulls the leg toward rest and it lags its
    command by kd / kp (50 ms with the default leg gains): the foot rises less than
    planned and touches down early and short, and the robot falls. With it the foot
    follows its path.

    Input ports:
      - ``q_ref`` (n, rad), ``v_ref`` (n, rad/s): the motion generator's joints.
      - ``base_pose_ref`` (7): reference waist pose [qw qx qy qz x y z] (m).
      - ``waist_rpy_ref`` (3, rad): reference waist attitude.
      - ``zmp_ref`` (2, m): reference ZMP in W.
      - ``support_feet`` (2): [left, right], 1.0 = support.
      - ``wrench_l``, ``wrench_r`` (6): measured [torque (N m); force (N)] about each
        sole origin, W axes.
      - ``zmp`` (2, m): measured ZMP (NaN when unloaded).
      - ``waist_rpy`` (3, rad), ``waist_angular_velocity`` (3, rad/s): the IMU.
      - ``p_waist`` (3, m): the measured waist origin (state estimator).
      - ``com`` (3, m), ``com_velocity`` (3, m/s): the measured CoM (capture step).
      - ``sole_poses`` (``SolePoses``, 8): measured [x, y, z (m), yaw (rad)] of the left,
        then the right sole (capture step: where the swing foot really landed).
      - ``joint_positions`` (n, rad, optional): the measured joints; without it the
        landing leg does not yield (``landing_yield``).
    Output ports:
      - ``desired_state`` (2 n): [q_cmd; v_cmd] for the plant's PD actuators.
      - ``stabilizer_state`` (13): the laws' integrators (see StabilizerState.to_vector).
      - ``capture_step_state`` (44, ``CaptureStepState.SIZE``): the capture step (``CaptureStepState.to_vector``):
        phase (0 idle, 1 swing, 2 landed, 3 re-anchor), side (0 left, 1 right), time in
        phase (s), swing start and landing sole origins (m), and the touchdown's records.
      - ``zmp_reference`` (2, m): the ZMP reference the ZMP control regulates to, in W:
        ``zmp_ref``, mapped into W after a capture step's touchdown.
      - ``reanchor`` (``ReanchorRequest.size_for(n + 7)``): a ``capture_step.ReanchorRequest``
        (count, q, CoM in m): the count goes up by one when a capture step's stance is
        published as the reference model's configuration q in W (``systems.capture_step``
        rule 5); zero before the first.
      - ``dcm_feedback`` (1): law 4's DCM feedback this tick, ``DCM_OFF`` (0),
        ``DCM_AFTER_STEP`` (1) or ``DCM_AFTER_PUSH`` (2): its ZMP target is set (the
        soles follow it while both are loaded and the ZMP is inside the polygon).
    """

    def __init__(self, gains: StabilizerGains, q0: np.ndarray, period: float = 0.005, *,
                 robot: RobotDescription = HUMANOID):
        super().__init__()
        gains.validate()
        self._gains = gains
        self._robot = robot
        # after a crossover's touchdown, until a follow-up step, the ankles of the narrow
        # crossed stance yield faster (step.D_foot_crossed)
        self._crossed_gains = dataclasses.replace(gains, foot=dataclasses.replace(gains.foot, D=gains.step.D_foot_crossed))
        self._period = float(period)
        self._plant = make_reference_plant(robot)
        self._plant_context = self._plant.CreateDefaultContext()
        self._soles = {s: self._plant.GetFrameByName(robot.sole_frames[s]) for s in SIDES}
        self._legs = make_leg_solver(self._plant, robot)
        self._leg_slices = {s: robot.limb_slice(f"{s}_leg") for s in SIDES}
        self._max_joint_rate = gains.joints.speed_fraction * joint_velocity_limits(self._plant)
        self._q_lower, self._q_upper = joint_position_limits(self._plant)
        self._step = StepReflex(gains, self._plant, self._plant_context, self._q_lower, self._q_upper, self._period,
                                robot=robot)

        n = robot.num_joints
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (robot.num_positions,):
            raise ValueError(f"q0: expected {robot.num_positions} generalized positions of {robot.name}, "
                             f"got shape {q0.shape}")
        self._ports = {}
        for name, size in (("q_ref", n), ("v_ref", n), ("base_pose_ref", 7), ("waist_rpy_ref", 3),
                           ("zmp_ref", 2), ("support_feet", 2), ("wrench_l", 6), ("wrench_r", 6),
                           ("zmp", 2), ("waist_rpy", 3), ("waist_angular_velocity", 3),
                           ("p_waist", 3), ("com", 3), ("com_velocity", 3), ("sole_poses", SolePoses.SIZE)):
            self._ports[name] = self.DeclareVectorInputPort(name, size)
        # optional: without it the landing leg does not yield (landing_yield)
        self._joint_positions_port = self.DeclareVectorInputPort("joint_positions", n)
        self._laws_state = self.DeclareDiscreteState(StabilizerState().to_vector())
        self._step_state = self.DeclareDiscreteState(CaptureStepState().to_vector())
        self._plant.SetPositions(self._plant_context, q0)
        self._zmp_reference_state = self.DeclareDiscreteState(
            self._plant.CalcCenterOfMassPositionInWorld(self._plant_context)[:2])
        self._command_state = self.DeclareDiscreteState(np.r_[q0[7:], np.zeros(n)])
        self._reanchor_state = self.DeclareDiscreteState(np.zeros(ReanchorRequest.size_for(robot.num_positions)))
        #: law 4's DCM feedback this tick: DCM_OFF, DCM_AFTER_STEP or DCM_AFTER_PUSH (the latch)
        self._dcm_state = self.DeclareDiscreteState(np.zeros(1))
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._period, offset_sec=0.0, update=self._update)
        self._desired_state_port = self.DeclareStateOutputPort("desired_state", self._command_state)
        self._stabilizer_state_port = self.DeclareStateOutputPort("stabilizer_state", self._laws_state)
        self._capture_step_state_port = self.DeclareStateOutputPort("capture_step_state", self._step_state)
        self._zmp_reference_port = self.DeclareStateOutputPort("zmp_reference", self._zmp_reference_state)
        self._reanchor_port = self.DeclareStateOutputPort("reanchor", self._reanchor_state)
        self._dcm_feedback_port = self.DeclareStateOutputPort("dcm_feedback", self._dcm_state)

    def get_desired_state_output_port(self):
        return self._desired_state_port

    def get_stabilizer_state_output_port(self):
        return self._stabilizer_state_port

    def get_zmp_reference_output_port(self):
        return self._zmp_reference_port

    def get_capture_step_state_output_port(self):
        return self._capture_step_state_port

    def get_reanchor_output_port(self):
        return self._reanchor_port

    def get_dcm_feedback_output_port(self):
        return self._dcm_feedback_port

    @property
    def gains(self) -> StabilizerGains:
        return self._gains

    @property
    def robot(self) -> RobotDescription:
        """The robot description the stabilizer commands."""
        return self._robot

    @property
    def legs(self):
        """The leg solver of its joint commands (``systems/leg_solver.py``)."""
        return self._legs

    def _update(self, context, discrete_state) -> None:
        u = {name: port.Eval(context) for name, port in self._ports.items()}
        u["sole_poses"] = SolePoses.from_vector(u["sole_poses"])
        # 1. the reference model's soles
        q = np.concatenate((u["base_pose_ref"], u["q_ref"]))
        q[:4] /= np.linalg.norm(q[:4])
        self._plant.SetPositions(self._plant_context, q)
        X = {s: self._soles[s].CalcPoseInWorld(self._plant_context) for s in SIDES}
        inputs = StabilizerInputs(
            zmp_ref=u["zmp_ref"], waist_rpy_ref=u["waist_rpy_ref"],
            support={"left": u["support_feet"][0] > 0.5, "right": u["support_feet"][1] > 0.5},
            wrench={"left": u["wrench_l"], "right": u["wrench_r"]}, zmp=u["zmp"],
            waist_rpy=u["waist_rpy"], waist_rate=u["waist_angular_velocity"],
            R_WS={s: X[s].rotation().matrix() for s in SIDES}, p_WS={s: X[s].translation() for s in SIDES})
        state = StabilizerState.from_vector(context.get_discrete_state(self._laws_state).get_value())
        R_WB = RotationMatrix(Quaternion(q[:4])).matrix()
        # 2. the step reflex's phase, support feet and touchdown records
        previous = CaptureStepState.from_vector(context.get_discrete_state(self._step_state).get_value())
        step_state = self._step.advance(previous, inputs, u, state.phi, R_WB)
        # 3. once landed, the landed map; the laws regulate the measured ZMP (W) toward the
        # static ZMP of the commanded stance, at touchdown toward the reference mapped into W
        correction = None
        if capture_step.landed(step_state):
            correction = self._step.correction(step_state, q[4:7], inputs)
            inputs.zmp_ref = self._step.landed_zmp_reference(
                previous, correction, u["zmp_ref"], context.get_discrete_state(self._zmp_reference_state).get_value())
        # from touchdown until its planned CoM path is at rest, the capture step does the
        # ZMP control's work (see stabilizer_laws, law 2); from then on the ankles drive the
        # capture point onto the (resting) plan's ZMP (law 4's DCM feedback)
        inputs.hold_zmp = capture_step.landed(step_state) and step_state.t < step_state.settle_time
        # 4. law 4's DCM feedback target
        discrete_state.get_mutable_value(self._dcm_state)[:] = self._dcm_feedback(context, step_state, inputs, u)
        # 5. laws 1-4 and the modified poses
        crossed = capture_step.crossed_stance_holds(step_state, u["com"], u["com_velocity"],
                                                    self._gains.step.D_foot_crossed_margin, self._robot)
        new = step(self._crossed_gains if crossed else self._gains, state, inputs, self._period, self._robot)
        p_B, R_B, soles = modified_poses(new, q[4:7], R_WB, inputs.p_WS, inputs.R_WS, self._legs.ankle_height)
        # 6. the step reflex's commands
        if step_state.phase == capture_step.SWING:
            p_B, soles = self._step.swing_command(step_state, u, inputs, p_B, R_B, soles)
        elif correction is not None:
            soles, inputs.zmp_ref, handover = self._step.landed_command(step_state, u, inputs, q, p_B, R_B, soles,
                                                                        correction)
            if handover is not None:
                count = ReanchorRequest.from_vector(context.get_discrete_state(self._reanchor_state).get_value()).count
                discrete_state.get_mutable_value(self._reanchor_state)[:] = ReanchorRequest(
                    count=count + 1, q=handover[0], com=handover[1]).to_vector()
        discrete_state.get_mutable_value(self._zmp_reference_state)[:] = inputs.zmp_ref
        soles = self._step.lower_lifted_soles(previous, step_state, u, correction, soles)
        # 7. leg IK, the landing leg's yield, joint limits
        q_cmd = u["q_ref"].copy()
        for s in SIDES:
            q_cmd[self._leg_slices[s]] = self._legs.solve(s, p_B, R_B, *soles[s])
        self._step.yield_landing_leg(step_state, q_cmd, lambda: self._measured_joints(context))
        q_previous = context.get_discrete_state(self._command_state).get_value()[:self._robot.num_joints]
        if self._gains.joints.enabled:
            q_cmd = limit_joints(q_previous, q_cmd, self._q_lower, self._q_upper, self._max_joint_rate,
                                 self._period)
        discrete_state.get_mutable_value(self._laws_state)[:] = new.to_vector()
        discrete_state.get_mutable_value(self._step_state)[:] = step_state.to_vector()
        # 8. the velocity command
        v_cmd = u["v_ref"].copy()
        self._step.swing_velocity(step_state, q_cmd, q_previous, v_cmd)
        discrete_state.get_mutable_value(self._command_state)[:] = np.concatenate((q_cmd, v_cmd))

    def _measured_joints(self, context):
        port = self._joint_positions_port
        return port.Eval(context) if port.HasValue(context) else None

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
