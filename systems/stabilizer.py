"""Stabilizer: the reflex controller between the motion generator and the PD actuators."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.framework import LeafSystem

from models.robot_description import HUMANOID
from systems import capture_step
from systems.capture_step import REANCHOR_SIZE, CaptureStepState, ReanchorRequest
from systems.humanoid_model import (ANKLE_HEIGHT, LEG_SLICES, NUM_JOINTS, SOLE_FRAMES, joint_position_limits,
                                    joint_velocity_limits, make_reference_plant)
from systems.leg_ik import hip_point, leg_ik, rot_x, rot_y, rot_z
from systems.stabilizer_laws import (SIDES, StabilizerGains, StabilizerInputs, StabilizerState, dcm_push_active,
                                     dcm_zmp_target, limit_joints, modified_poses, step)


#: A sole carrying more than this (N) after a capture step stands where it is measured.
LOADED_SOLE = 100.0


#: rad: a crossover's swing leg is kept this far inside its hip roll limits
HIP_ROLL_MARGIN = 0.02

#: the ``dcm_feedback`` output: law 4's DCM feedback off, after a capture step, after a push ridden out
DCM_OFF, DCM_AFTER_STEP, DCM_AFTER_PUSH = 0.0, 1.0, 2.0


class Stabilizer(LeafSystem):
    """Body inclination, ZMP and foot adjustment control (``systems/stabilizer_laws.py``
    has every law, with units and clamps).

    Every ``period`` s a periodic discrete update reads the ports, steps the laws, and
    turns the modified waist and sole poses into leg joint commands with the legs'
    analytic IK, on its own copy of the reference model; the output copies the state.
    Arms, chest, neck and hands pass through unchanged.

    Capture step (``systems/capture_step.py``, law 5, beyond the paper): during the swing
    the swing sole is commanded through the measured waist pose, so that it lands at its
    target in W although the body tips about the stance foot; after touchdown every sole
    goes through ``capture_step.landed_correction`` (continuous at touchdown, then righting
    the body above the middle of the new stance), and the ZMP control's reference is
    mapped into W the same way. ``step_reanchor_time`` s after touchdown the commanded
    stance is published on ``reanchor`` for the RMC generator and the supervisor to
    adopt (a departure from the paper, where only the operator moves feet and the
    generator integrates its reference alone). A swing waiting to lift
    (``capture_step.waiting_to_lift``: the stance sole carries less than
    ``step_lift_load``) leaves the swing sole to the laws, as a support sole, and commands
    the stance sole ``step_press`` below its ground pose through the measured waist, so
    that it comes down and takes the load before the other foot lifts. During the swing
    the commanded waist comes down by ``step_crouch`` and the swing ankle is kept within
    ``step_reach`` of the leg's length from the measured hip; in a crossover the waist
    also leans ahead (``crossover_lean``, more as the plan lies beyond the leg's reach:
    ``crossover_lean_far``, ``capture_step.crossover_reach_scale``) and the swing ankle
    is kept within its hip roll's range, ``HIP_ROLL_MARGIN`` inside the limits
    (``capture_step.within_hip_roll``). A crossover's follow-up step (``follow_step``,
    capture_step rule 4b) swings the stance foot within the landed phase: that sole is
    commanded through the measured waist and is no support foot until it lands, when the
    landed phase is recorded anew with the crossed foot as the stance (which the
    supervisor, still in LS or RS, does not know as a support foot: after touchdown both
    feet are support for every law). After touchdown a sole lifted by the body's rocking
    is commanded ``step_reach_down`` of its measured height above its ground lower
    (``capture_step.reach_down``, followed with ``step_reach_time``), and for
    ``landing_yield_time`` s the landing leg's joint commands are moved ``landing_yield``
    of the way toward the measured joints from its sole's first contact
    (``capture_step.landing_yield``): the leg
    bent by the impact is not sprung back, which would throw the body off both feet. Once the step's
    planned path is at rest, the soles' CoPs in double support add up to the ZMP that
    drives the measured capture point onto that path's ZMP (``dcm_feedback``, law 4's DCM
    feedback, ``stabilizer_laws.dcm_zmp_target``); after a push ridden out in double
    support, onto the reference ZMP (``dcm_push``, ``stabilizer_laws.dcm_push_active``,
    its latch in the ``dcm_feedback`` state).

    Every joint command, arms included, stays within its joint's declared position limits
    and moves at most ``joint_speed_fraction`` of its declared velocity limit per second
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
      - ``q_ref`` (30, rad), ``v_ref`` (30, rad/s): the motion generator's joints.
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
      - ``sole_poses`` (8): measured [x, y, z (m), yaw (rad)] of the left, then the right
        sole (capture step: where the swing foot really landed).
      - ``joint_positions`` (30, rad, optional): the measured joints; without it the
        landing leg does not yield (``landing_yield``).
    Output ports:
      - ``desired_state`` (60): [q_cmd; v_cmd] for the plant's PD actuators.
      - ``stabilizer_state`` (13): the laws' integrators (see StabilizerState.to_vector).
      - ``capture_step_state`` (44, ``CaptureStepState.SIZE``): the capture step (``CaptureStepState.to_vector``):
        phase (0 idle, 1 swing, 2 landed, 3 re-anchor), side (0 left, 1 right), time in
        phase (s), swing start and landing sole origins (m), and the touchdown's records.
      - ``zmp_reference`` (2, m): the ZMP reference the ZMP control regulates to, in W:
        ``zmp_ref``, mapped into W after a capture step's touchdown.
      - ``reanchor`` (``ReanchorRequest.SIZE``): a ``capture_step.ReanchorRequest`` (count, q, CoM in m): the count goes up by one when a
        capture step's stance is published as the reference model's configuration q in
        W (``systems.capture_step`` rule 5); zero before the first.
      - ``dcm_feedback`` (1): law 4's DCM feedback this tick, ``DCM_OFF`` (0),
        ``DCM_AFTER_STEP`` (1) or ``DCM_AFTER_PUSH`` (2): its ZMP target is set (the
        soles follow it while both are loaded and the ZMP is inside the polygon).
    """

    def __init__(self, gains: StabilizerGains, q0: np.ndarray, period: float = 0.005):
        super().__init__()
        gains.validate()
        self._gains = gains
        # after a crossover's touchdown, until a follow-up step, the ankles of the narrow
        # crossed stance yield faster (D_foot_crossed)
        self._crossed_gains = dataclasses.replace(gains, D_foot=gains.D_foot_crossed)
        self._period = float(period)
        self._plant = make_reference_plant()
        self._plant_context = self._plant.CreateDefaultContext()
        self._soles = {s: self._plant.GetFrameByName(SOLE_FRAMES[s]) for s in SIDES}
        self._max_joint_rate = gains.joint_speed_fraction * joint_velocity_limits(self._plant)
        self._q_lower, self._q_upper = joint_position_limits(self._plant)
        #: each hip roll's range (rad), HIP_ROLL_MARGIN inside its limits
        self._hip_roll_range = {s: (self._q_lower[LEG_SLICES[s]][1] + HIP_ROLL_MARGIN,
                                    self._q_upper[LEG_SLICES[s]][1] - HIP_ROLL_MARGIN) for s in SIDES}
        #: each ankle pitch's limits (rad)
        self._ankle_pitch_range = {s: (self._q_lower[LEG_SLICES[s]][4], self._q_upper[LEG_SLICES[s]][4]) for s in SIDES}

        n = NUM_JOINTS
        self._ports = {}
        for name, size in (("q_ref", n), ("v_ref", n), ("base_pose_ref", 7), ("waist_rpy_ref", 3),
                           ("zmp_ref", 2), ("support_feet", 2), ("wrench_l", 6), ("wrench_r", 6),
                           ("zmp", 2), ("waist_rpy", 3), ("waist_angular_velocity", 3),
                           ("p_waist", 3), ("com", 3), ("com_velocity", 3), ("sole_poses", 8)):
            self._ports[name] = self.DeclareVectorInputPort(name, size)
        # optional: without it the landing leg does not yield (landing_yield)
        self._joint_positions_port = self.DeclareVectorInputPort("joint_positions", n)
        self._laws_state = self.DeclareDiscreteState(StabilizerState().to_vector())
        self._step_state = self.DeclareDiscreteState(CaptureStepState().to_vector())
        self._plant.SetPositions(self._plant_context, q0)
        self._zmp_reference_state = self.DeclareDiscreteState(
            self._plant.CalcCenterOfMassPositionInWorld(self._plant_context)[:2])
        self._command_state = self.DeclareDiscreteState(np.r_[q0[7:], np.zeros(n)])
        self._reanchor_state = self.DeclareDiscreteState(np.zeros(REANCHOR_SIZE))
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

    def _update(self, context, discrete_state) -> None:
        u = {name: port.Eval(context) for name, port in self._ports.items()}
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
        previous = CaptureStepState.from_vector(context.get_discrete_state(self._step_state).get_value())
        step_state = capture_step.update(self._gains, previous, inputs, u["com"], u["com_velocity"], self._period)
        state = StabilizerState.from_vector(context.get_discrete_state(self._laws_state).get_value())
        R_WB = RotationMatrix(Quaternion(q[:4])).matrix()
        swing = step_state.swing_side if step_state.phase != capture_step.IDLE else None
        correction = None
        following = step_state.phase == capture_step.LANDED and step_state.follow == 1
        if swing is not None:
            # a swing waiting to lift keeps its foot as a support foot of every law
            inputs.support[swing] = (capture_step.landed(step_state)
                                     or capture_step.waiting_to_lift(step_state, self._gains))
            if capture_step.landed(step_state):
                # the stance foot: after a follow-up step the crossed foot, which the
                # supervisor does not know as a support foot; during it, in the air
                inputs.support[step_state.stance_side] = not following
        if capture_step.landed(step_state):
            if previous.phase == capture_step.SWING or (previous.follow == 1 and step_state.follow == 2):
                # records the soles into inputs too
                self._touchdown(step_state, u, inputs, rot_x(state.phi[0]) @ rot_y(state.phi[1]) @ R_WB)
            else:
                self._follow_loaded_soles(step_state, u)
                self._landed_soles(step_state, inputs)
            correction = self._correction(step_state, q[4:7], inputs)
            # the laws regulate the measured ZMP (W) toward the static ZMP of the commanded
            # stance (computed last tick, below), at touchdown toward the reference mapped into W
            inputs.zmp_ref = (capture_step.to_world(correction, np.r_[u["zmp_ref"], 0.0])[:2]
                              if previous.phase == capture_step.SWING else
                              context.get_discrete_state(self._zmp_reference_state).get_value().copy())
        # from touchdown until its planned CoM path is at rest, the capture step does the
        # ZMP control's work (see stabilizer_laws, law 2); from then on the ankles drive the
        # capture point onto the (resting) plan's ZMP (law 4's DCM feedback)
        inputs.hold_zmp = capture_step.landed(step_state) and step_state.t < step_state.settle_time
        discrete_state.get_mutable_value(self._dcm_state)[:] = self._dcm_feedback(context, step_state, inputs, u,
                                                                                  following)
        crossed = capture_step.crossed_stance_holds(step_state, u["com"], u["com_velocity"],
                                                    self._gains.D_foot_crossed_margin)
        new = step(self._crossed_gains if crossed else self._gains, state, inputs, self._period)
        p_B, R_B, soles = modified_poses(new, q[4:7], R_WB, inputs.p_WS, inputs.R_WS, ANKLE_HEIGHT)
        if step_state.phase == capture_step.SWING:
            g = self._gains
            duration = capture_step.swing_duration(g, step_state.crossover)
            p_B = p_B - np.array([0.0, 0.0, capture_step.swing_crouch(step_state, duration, g.step_crouch)])
            if step_state.crossover:
                stance = step_state.stance_side
                far = capture_step.crossover_reach_scale(step_state.p_land, inputs.p_WS[stance], inputs.R_WS[stance],
                                                         g.crossover_far, g.crossover_far_span)
                lean = g.crossover_lean + far * g.crossover_lean_far
                p_B = p_B + capture_step.crossover_lean(step_state, duration, lean)
            R_meas = RotationMatrix(RollPitchYaw(u["waist_rpy"])).matrix()
            R_target = soles[swing][1]
            apex = capture_step.swing_apex(step_state, g.step_height, g.step_height_side)
            p_target = capture_step.swing_position(step_state, duration, apex)
            p_hip = hip_point(swing, u["p_waist"], R_meas)
            to_ankle = R_target @ np.array([0.0, 0.0, ANKLE_HEIGHT])
            p_ankle = capture_step.within_reach(p_hip, p_target + to_ankle, g.step_reach * (HUMANOID.leg.thigh + HUMANOID.leg.shank))
            if step_state.crossover:
                p_ankle = capture_step.within_hip_roll(p_hip, R_meas, p_ankle, self._hip_roll_range[swing])
            p_target = p_ankle - to_ankle
            if not capture_step.waiting_to_lift(step_state, self._gains):
                soles[swing] = capture_step.through_measured_waist(p_B, R_B, u["p_waist"], R_meas, p_target,
                                                                   R_target)
            else:
                # the swing sole stays where the laws put it; the stance sole is pressed onto
                # its ground pose through the measured waist until it carries the lift load
                stance = step_state.stance_side
                p_ground = np.asarray(inputs.p_WS[stance], float) - np.array([0.0, 0.0, g.step_press])
                soles[stance] = capture_step.through_measured_waist(p_B, R_B, u["p_waist"], R_meas, p_ground,
                                                                    inputs.R_WS[stance])
        elif correction is not None:
            # through the reference waist (not p_B): the ZMP control's (held) dp still
            # moves the waist against the feet
            R_c, p_c = correction
            soles = {s: (p_c + R_c @ p, R_c @ R) for s, (p, R) in soles.items()}
            if following:
                soles[step_state.stance_side] = self._follow_sole(step_state, u, p_B, R_B)
            # the split stance's legs move the CoM against the reference model's: the static
            # ZMP reference is the CoM of the commanded stance without the ZMP control's dp
            q_static = self._stance_configuration(q, R_B, soles)
            com = capture_step.to_world(correction, self._plant.CalcCenterOfMassPositionInWorld(self._plant_context))
            # ... moved by the planned CoM acceleration: the ZMP of the planned path
            g = self._gains
            accel = capture_step.landed_acceleration(step_state, g.step_rest_time, step_state.settle_time,
                                                     inputs.p_WS, inputs.R_WS)
            omega2 = capture_step.GRAVITY / max(com[2] - step_state.p_stance[2], 0.1)
            inputs.zmp_ref = com[:2] - accel / omega2
            steering = step_state.t > g.step_reanchor_time - g.step_steer_window
            publishing = step_state.phase == capture_step.REANCHOR and step_state.reanchor_ticks == 0
            if steering or publishing:
                q_W, com_W = self._anchor_configuration(q_static, correction, inputs)
            if steering:
                # bring the handed-over stance's CoM onto the line through the sole centres,
                # where the supervisor's reference will be: no r_ref against CoM error for the
                # generator to correct at once
                error = capture_step.off_segment(com_W[:2], inputs.p_WS, inputs.R_WS)
                step_state.waist_offset = step_state.waist_offset + (self._period / g.step_steer_time) * error
            if publishing:
                previous_request = ReanchorRequest.from_vector(context.get_discrete_state(self._reanchor_state).get_value())
                discrete_state.get_mutable_value(self._reanchor_state)[:] = ReanchorRequest(
                    count=previous_request.count + 1, q=q_W, com=com_W).to_vector()
        discrete_state.get_mutable_value(self._zmp_reference_state)[:] = inputs.zmp_ref
        step_state.ground = capture_step.lowest_soles(previous, step_state, u["sole_poses"][[2, 6]])
        if correction is not None:
            soles = self._reach_down(step_state, u, correction, soles,
                                     skip=step_state.stance_side if following else None)
        else:
            step_state.reach = np.zeros(2)
        q_cmd = u["q_ref"].copy()
        for s in SIDES:
            q_cmd[LEG_SLICES[s]] = leg_ik(s, p_B, R_B, *soles[s])
        yield_fraction = capture_step.landing_yield(step_state, self._gains.landing_yield,
                                                    self._gains.landing_yield_time)
        if yield_fraction > 0.0 and self._joint_positions_port.HasValue(context):
            leg = LEG_SLICES[step_state.swing_side]
            q_cmd[leg] = capture_step.yielded(q_cmd[leg], self._joint_positions_port.Eval(context)[leg],
                                              yield_fraction)
        q_previous = context.get_discrete_state(self._command_state).get_value()[:NUM_JOINTS]
        if self._gains.joint_limits:
            q_cmd = limit_joints(q_previous, q_cmd, self._q_lower, self._q_upper, self._max_joint_rate,
                                 self._period)
        discrete_state.get_mutable_value(self._laws_state)[:] = new.to_vector()
        discrete_state.get_mutable_value(self._step_state)[:] = step_state.to_vector()
        v_cmd = u["v_ref"].copy()
        if self._gains.swing_feedforward and (step_state.phase == capture_step.SWING or following):
            leg = LEG_SLICES[step_state.stance_side if following else step_state.swing_side]
            v_cmd[leg] = (q_cmd[leg] - q_previous[leg]) / self._period
        discrete_state.get_mutable_value(self._command_state)[:] = np.concatenate((q_cmd, v_cmd))

    def _dcm_feedback(self, context, step_state: CaptureStepState, inputs: StabilizerInputs, u: dict,
                      following: bool) -> float:
        """Law 4's DCM feedback this tick (``DCM_OFF``, ``DCM_AFTER_STEP``, ``DCM_AFTER_PUSH``);
        unless off, sets ``inputs.zmp_target`` (``stabilizer_laws.dcm_zmp_target``). After a
        capture step once its planned path is at rest (not during a follow-up swing); idle,
        after a push ridden out in double support while ``stabilizer_laws.dcm_push_active``
        (its latch: last tick's answer)."""
        g = self._gains
        if not g.dcm_feedback:
            return DCM_OFF
        if capture_step.landed(step_state):
            if following or inputs.hold_zmp:
                return DCM_OFF
            mode, z_ground = DCM_AFTER_STEP, step_state.p_stance[2]
        else:
            supports = [s for s in SIDES if inputs.support[s]]
            if not (g.dcm_push and step_state.phase == capture_step.IDLE and supports):
                return DCM_OFF
            mode, z_ground = DCM_AFTER_PUSH, min(inputs.p_WS[s][2] for s in supports)
        xi, _ = capture_step.capture_point(u["com"], u["com_velocity"], z_ground=z_ground)
        if mode == DCM_AFTER_PUSH and not dcm_push_active(
                context.get_discrete_state(self._dcm_state).get_value()[0] == DCM_AFTER_PUSH, xi, inputs.zmp_ref,
                context.get_discrete_state(self._zmp_reference_state).get_value(), len(supports) == 2,
                self._period, g.dcm_push_on):
            return DCM_OFF
        inputs.zmp_target = dcm_zmp_target(xi, inputs.zmp_ref, g.k_dcm, g.max_dcm_offset)
        return mode

    # -- the capture step's touchdown and re-anchoring ---------------------------------------

    def _touchdown(self, step_state: CaptureStepState, u: dict, inputs: StabilizerInputs, R_B) -> None:
        """Records the touchdown: both soles where they really are (the stance sole may have
        slid while the body tipped about its edge), the commanded waist against the measured
        one, and the CoM's rest point."""
        swing, stance = step_state.swing_side, step_state.stance_side
        i, j = 4 * capture_step.SIDE_INDEX[swing], 4 * capture_step.SIDE_INDEX[stance]
        step_state.p_land[:2] = u["sole_poses"][i:i + 2]
        # after a follow-up step the stance is the crossed foot, already landed (not the
        # reference model's lifted free foot)
        z_stance = step_state.p_stance[2] if step_state.follow == 2 else inputs.p_WS[stance][2]
        step_state.p_stance = np.r_[u["sole_poses"][j:j + 2], z_stance]
        step_state.yaw_land = np.array([u["sole_poses"][i + 3], u["sole_poses"][j + 3]])
        self._landed_soles(step_state, inputs)
        R_meas = RotationMatrix(RollPitchYaw(u["waist_rpy"])).matrix()
        step_state.p_waist_land = np.asarray(u["p_waist"], float).copy()
        step_state.tilt_land = capture_step.rotation_vector(R_B @ R_meas.T)
        xi, _ = capture_step.capture_point(u["com"], u["com_velocity"], z_ground=step_state.p_land[2])
        step_state.com_rest = capture_step.rest_point(xi, inputs.p_WS, inputs.R_WS, self._gains.step_rest_margin)
        step_state.settle_fraction = capture_step.settle_fraction(step_state, self._gains)
        step_state.settle_time = capture_step.settle_duration(
            step_state.com_rest, inputs.p_WS, inputs.R_WS, self._gains.step_settle_time,
            self._gains.step_settle_distance, step_state.settle_fraction)
        step_state.waist_offset = u["p_waist"][:2] - u["com"][:2]
        step_state.crouch = capture_step.crouch_for_reach(
            inputs.p_WS, inputs.R_WS, float(u["p_waist"][2]) - min(p[2] for p in inputs.p_WS.values()))
        # ... but not so far that an ankle, with the waist upright at the end of its path,
        # stands at its pitch limit (the rear ankle of a long split stance)
        p_waist = np.r_[capture_step.settle_point(step_state.com_rest, inputs.p_WS, inputs.R_WS,
                                                  step_state.settle_fraction) + step_state.waist_offset,
                        u["p_waist"][2]]
        step_state.crouch = capture_step.crouch_within_ankle_range(
            step_state.crouch, p_waist, rot_z(math.atan2(R_B[1, 0], R_B[0, 0])), inputs.p_WS, inputs.R_WS,
            self._ankle_pitch_range, self._gains.step_ankle_margin)

    def _follow_loaded_soles(self, step_state: CaptureStepState, u: dict) -> None:
        """A loaded sole's recorded pose follows the measured one (time constant
        ``step_rest_time``): the legs do not push against where a foot really stands, and
        at the hand-over the stance is the one the supervisor measures."""
        a = self._period / self._gains.step_rest_time
        for side, p, k in ((step_state.swing_side, step_state.p_land, 0),
                           (step_state.stance_side, step_state.p_stance, 1)):
            if float(u[f"wrench_{side[0]}"][5]) > LOADED_SOLE:
                i = 4 * capture_step.SIDE_INDEX[side]
                p[:2] += a * (u["sole_poses"][i:i + 2] - p[:2])
                step_state.yaw_land[k] += a * (u["sole_poses"][i + 3] - step_state.yaw_land[k])

    def _follow_sole(self, step_state: CaptureStepState, u: dict, p_B, R_B):
        """The follow-up step's sole (commanded world) on its swing (capture_step, rule 4b),
        commanded through the measured waist, its ankle within reach of the measured hip;
        its back-off grows as the measured crossed sole slides toward it."""
        g = self._gains
        side = step_state.stance_side
        R_meas = RotationMatrix(RollPitchYaw(u["waist_rpy"])).matrix()
        R_target = rot_z(step_state.yaw_land[1])
        crossed = step_state.swing_side
        k = 4 * capture_step.SIDE_INDEX[crossed]
        step_state.follow_back = min(step_state.follow_back, capture_step.follow_back_off(
            side, step_state.follow_start, R_target,
            crossed, u["sole_poses"][k:k + 3], rot_z(u["sole_poses"][k + 3])))
        p_target = capture_step.swing_position(capture_step.follow_state(step_state), g.step_time,
                                               g.follow_step_height, soft=g.follow_soft_landing)
        to_ankle = R_target @ np.array([0.0, 0.0, ANKLE_HEIGHT])
        p_ankle = capture_step.within_reach(hip_point(side, u["p_waist"], R_meas), p_target + to_ankle,
                                            g.step_reach * (HUMANOID.leg.thigh + HUMANOID.leg.shank))
        return capture_step.through_measured_waist(p_B, R_B, u["p_waist"], R_meas, p_ankle - to_ankle, R_target)

    def _reach_down(self, step_state: CaptureStepState, u: dict, correction, soles: dict, skip=None) -> dict:
        """``soles`` (commanded world) with each sole the body's rocking has lifted lowered
        toward its ground along the commanded world's vertical (capture_step, rule 4); not
        the ``skip`` side (on its follow-up swing)."""
        down = correction[0] @ np.array([0.0, 0.0, 1.0])
        lowered = {}
        for s, (p, R) in soles.items():
            k = capture_step.SIDE_INDEX[s]
            if s == skip:
                step_state.reach[k] = 0.0
                lowered[s] = (p, R)
                continue
            z = float(u["sole_poses"][4 * k + 2])
            target = capture_step.reach_down(step_state, s, z, float(u[f"wrench_{s[0]}"][5]),
                                             self._gains.contact_force, self._gains.step_reach_down)
            step_state.reach[k] = capture_step.smooth_reach(step_state.reach[k], target, self._period,
                                                            self._gains.step_reach_time)
            lowered[s] = (p - step_state.reach[k] * down, R)
        return lowered

    @staticmethod
    def _landed_soles(step_state: CaptureStepState, inputs: StabilizerInputs) -> None:
        p_WS, R_WS = capture_step.landed_soles(step_state)
        inputs.p_WS.update(p_WS)
        inputs.R_WS.update(R_WS)

    def _correction(self, step_state: CaptureStepState, p_WB_ref, inputs: StabilizerInputs):
        g = self._gains
        return capture_step.landed_correction(step_state, p_WB_ref, g.step_upright_time, g.step_rest_time,
                                              step_state.settle_time, inputs.p_WS, inputs.R_WS)

    def _stance_configuration(self, q, R_B, soles) -> np.ndarray:
        """The reference model's q with the legs reaching ``soles`` from the reference waist
        (the commanded world); left in the reference plant's context."""
        q_static = q.copy()
        for s in SIDES:
            q_static[7:][LEG_SLICES[s]] = leg_ik(s, q[4:7], R_B, *soles[s])
        self._plant.SetPositions(self._plant_context, q_static)
        return q_static

    def _anchor_configuration(self, q_static, correction, inputs):
        """(q, CoM): the commanded stance as a configuration of the reference model in W,
        the waist mapped into W, the legs reaching the landed soles (without the laws'
        offsets, which go on acting on top of it)."""
        R_c, _ = correction
        p_W = capture_step.to_world(correction, q_static[4:7])
        R_W = R_c.T @ RotationMatrix(Quaternion(q_static[:4] / np.linalg.norm(q_static[:4]))).matrix()
        q_W = q_static.copy()
        q_W[:4] = RotationMatrix(R_W).ToQuaternion().wxyz()
        q_W[4:7] = p_W
        for s in SIDES:
            q_W[7:][LEG_SLICES[s]] = leg_ik(s, p_W, R_W, inputs.p_WS[s], inputs.R_WS[s])
        q_W[7:] = np.clip(q_W[7:], self._q_lower, self._q_upper)  # as the generator would, at once
        self._plant.SetPositions(self._plant_context, q_W)
        return q_W, self._plant.CalcCenterOfMassPositionInWorld(self._plant_context)
