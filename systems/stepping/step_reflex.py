"""The step reflex's kernel: the capture step's commands around the Stabilizer's laws (law 5,
beyond the paper).

``systems/stepping/capture_step.py`` holds the step's math (trigger, landing plan, swing path,
landed map, follow-up, crouch); :class:`StepReflex` turns it into sole and waist commands
on top of the paper's laws, in two halves of one 5 ms tick that
``systems/stepping/step_reflex_system.py`` (the LeafSystem) publishes on its ports:

1. :meth:`StepReflex.plan` (a :class:`StepPlan`, before the laws): this tick's phase, the
   laws' support feet and soles (the landed soles once landed), the landed map and the
   ZMP reference mapped by it and whether law 2 holds.
2. :meth:`StepReflex.command` (a :class:`StepCommand`, on the laws' modified poses): the
   swing or landed sole and waist commands, the lowered lifted soles, the landing leg's
   yield, the swing leg's feed-forward, the re-anchor hand-over and the state to keep.

The Stabilizer applies the plan to its inputs, steps its laws, and turns the command into
joints (its IK, the yield, law 6). Plain numpy and Drake math; no ports.

What it commands, by phase (``capture_step.IDLE``, ``SWING``, ``LANDED``, ``REANCHOR``):

- **Swing.** The swing sole is commanded through the measured waist pose, so that it lands
  at its target in W although the body tips about the stance foot; the commanded waist
  comes down by ``step.crouch`` (accelerating down at most ``step.crouch_accel`` g,
  ``capture_step.bounded_crouch_peak``) and the swing ankle is kept within ``step.reach`` of the
  leg's length from the measured hip; in a step from single support the crouch goes only as
  fast as the stance sole stays loaded (``step.crouch_load``, ``capture_step.crouch_rate``). In a crossover the waist also leans ahead
  (``crossover_lean``, more as the plan lies beyond the leg's reach: ``crossover_lean_far``,
  ``capture_step.crossover_reach_scale``) and the swing ankle is kept within its hip roll's
  range, ``HIP_ROLL_MARGIN`` inside the limits (``capture_step.within_hip_roll``). A swing
  waiting to lift (``capture_step.waiting_to_lift``: from double support, the stance sole
  carries less than ``step.lift_load`` and xi is inside the polygon) leaves the swing sole to the laws, as a support sole, and commands the
  stance sole ``step.press`` below its ground pose through the measured waist, so that it
  comes down and takes the load before the other foot lifts.
- **Touchdown.** Both soles are recorded where they really are, the commanded waist
  against the measured one, and the CoM's rest point (:meth:`StepReflex.record`).
- **Landed.** Every sole goes through ``capture_step.landed_correction`` (continuous at
  touchdown, then righting the body above the middle of the new stance), and the ZMP
  control's reference is mapped into W the same way, then becomes the static ZMP of the
  commanded stance moved by the planned CoM acceleration. A crossover's follow-up step
  (``follow_step``, capture_step rule 4b) swings the stance foot within the landed phase:
  that sole is commanded through the measured waist and is no support foot until it lands,
  when the landed phase is recorded anew with the crossed foot as the stance. A sole lifted
  by the body's rocking is commanded ``step.reach_down`` of its measured height above its
  ground lower (``capture_step.reach_down``, followed with ``step.reach_time``), and for
  ``landing_yield_time`` s from its sole's first contact the landing leg's joint commands
  are moved ``landing_yield`` of the way toward the measured joints
  (``capture_step.landing_yield``): the leg bent by the impact is not sprung back, which
  would throw the body off both feet. A crossover's crossed leg yields on its contact's
  tick and through the follow-up swing, past the joint rate limit
  (``capture_step.yields_at_once``: it lands lagging its command).
- **Re-anchor.** ``step.reanchor_time`` s after touchdown the commanded stance is
  published as a configuration of the reference model in W (the step reflex's
  ``reanchor`` port) for the RMC generator and the supervisor to adopt (a departure from
  the paper, where only the operator moves feet); in the ``step.steer_window`` before, the
  CoM of the handed-over stance is steered onto the line through the sole centres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix

from models.robot_description import HUMANOID, RobotDescription
from systems.stepping import capture_step
from systems.stepping.capture_step import CaptureStepState
from systems.balance.leg_ik import rot_x, rot_y, rot_z
from systems.balance.leg_solver import make_leg_solver
from systems.balance.stabilizer_laws import SIDES, StabilizerGains

#: A sole carrying more than this (N) after a capture step stands where it is measured.
LOADED_SOLE = 100.0

#: rad: a crossover's swing leg is kept this far inside its hip roll limits
HIP_ROLL_MARGIN = 0.02


@dataclass
class StepInputs:
    """What the step reads of one tick's references and measurements (W, SI units)."""
    zmp_ref: np.ndarray            # (2) m, the static ZMP reference
    support: dict                  # side -> bool, the supervisor's support feet
    wrench: dict                   # side -> (6) [torque; force] about the sole origin, W axes
    R_WS: dict                     # side -> (3x3) reference sole orientation
    p_WS: dict                     # side -> (3) reference sole origin (m)


@dataclass
class StepPlan:
    """What the laws take from the step reflex this tick (the ``step_plan`` port)."""
    previous: CaptureStepState = field(default_factory=CaptureStepState)  # at the tick's start
    state: CaptureStepState = field(default_factory=CaptureStepState)     # after this tick's transition
    support: dict | None = None    # side -> bool: the laws' support feet (None: the supervisor's)
    p_WS: dict | None = None       # side -> (3) m: the soles the laws hold (None: the reference model's)
    R_WS: dict | None = None       # side -> (3x3)
    correction: tuple | None = None  # once landed, the landed map (R_c, p_c) from the reference world into W
    zmp_ref: np.ndarray | None = None  # once landed, the ZMP reference (W, m) the laws regulate to
    hold_zmp: bool = False         # law 2 holds its offset (the planned CoM path does its work)


@dataclass
class StepCommand:
    """The step reflex's commands on top of the laws' modified poses (the ``step_command`` port)."""
    p_B: np.ndarray = field(default_factory=lambda: np.zeros(3))  # commanded waist origin (m, W)
    soles: dict | None = None      # side -> (p (3) m, R (3x3)): commanded sole poses (W)
    state: CaptureStepState = field(default_factory=CaptureStepState)  # the step's state to keep
    zmp_reference: np.ndarray | None = None  # once landed, next tick's ZMP reference (W, m)
    handover: tuple | None = None  # (q, CoM) in W on the tick the new stance is published
    yield_side: str | None = None  # the leg whose joint commands move toward the measured joints ...
    yield_fraction: float = 0.0    # ... by this fraction (capture_step.landing_yield) ...
    yield_at_once: bool = False    # ... after the joint rate limit, not before it (capture_step.yields_at_once)
    feedforward_side: str | None = None  # the leg whose velocity command is its command's rate


class StepReflex:
    """The capture step's plan and commands for one tick (:meth:`plan`, :meth:`command`).

    ``u`` is the tick's measurements by port name: ``com``, ``com_velocity`` (m, m/s),
    ``sole_poses`` (a ``SolePoses``), ``waist_rpy`` (rad), ``p_waist`` (m), ``wrench_l``,
    ``wrench_r``; ``inputs`` a :class:`StepInputs`.

    ``plant`` and ``plant_context`` are a reference model of ``robot`` (the stance
    configurations are evaluated on it); ``q_lower``, ``q_upper`` (rad) its joint
    position limits; ``period`` (s) the tick; ``robot`` the description of the robot in
    ``plant`` (its soles and legs; the legs solved by a leg solver of the reflex's own,
    ``systems/balance/leg_solver.py``).
    """

    def __init__(self, gains: StabilizerGains, plant, plant_context, q_lower: np.ndarray, q_upper: np.ndarray,
                 period: float, *, robot: RobotDescription = HUMANOID):
        self._gains = gains
        self._plant = plant
        self._plant_context = plant_context
        self._period = float(period)
        self._q_lower, self._q_upper = q_lower, q_upper
        self._robot = robot
        self._legs = make_leg_solver(plant, robot)
        self._weight = plant.CalcTotalMass(plant_context) * capture_step.GRAVITY   # N
        self._leg_slices = {s: robot.limb_slice(f"{s}_leg") for s in SIDES}
        self._leg_reach = gains.step.reach * self._legs.leg_length
        roll, pitch = robot.leg_index("hip_roll"), robot.leg_index("ankle_pitch")
        #: each hip roll's range (rad), HIP_ROLL_MARGIN inside its limits
        self._hip_roll_range = {s: (q_lower[self._leg_slices[s]][roll] + HIP_ROLL_MARGIN,
                                    q_upper[self._leg_slices[s]][roll] - HIP_ROLL_MARGIN) for s in SIDES}
        #: each ankle pitch's limits (rad)
        self._ankle_pitch_range = {s: (q_lower[self._leg_slices[s]][pitch], q_upper[self._leg_slices[s]][pitch])
                                   for s in SIDES}

    # -- the tick's two halves -----------------------------------------------------------------

    def plan(self, previous: CaptureStepState, inputs: StepInputs, u: dict, tilt, R_WB, q,
             last_reference) -> StepPlan:
        """Before the laws: this tick's step state (:meth:`advance`) and what the laws take
        from it. ``q`` is the reference configuration (base quaternion normalized), ``R_WB``
        its waist attitude, ``tilt`` the laws' waist correction phi (rad), ``last_reference``
        the ZMP reference (W, m) the laws regulated to last tick. Sets ``inputs``' support
        feet and, once landed, its soles."""
        state = self.advance(previous, inputs, u, tilt, R_WB)
        plan = StepPlan(previous=previous, state=state)
        if state.phase == capture_step.IDLE:
            return plan
        plan.support, plan.p_WS, plan.R_WS = dict(inputs.support), dict(inputs.p_WS), dict(inputs.R_WS)
        if capture_step.landed(state):
            plan.correction = self.correction(state, q[4:7], inputs)
            plan.zmp_ref = self.landed_zmp_reference(previous, plan.correction, inputs.zmp_ref, last_reference)
            # from touchdown until its planned CoM path is at rest, the capture step does the
            # ZMP control's work (stabilizer_laws, law 2)
            plan.hold_zmp = state.t < state.settle_time
        return plan

    def command(self, plan: StepPlan, inputs: StepInputs, u: dict, q, p_B, R_B, soles: dict) -> StepCommand:
        """On the laws' modified waist (``p_B``, ``R_B``) and ``soles`` (side -> (p, R), W):
        the swing or landed commands, the lifted soles lowered, the landing leg's yield and
        the swing leg's feed-forward (``plan`` and ``inputs`` as :meth:`plan` left them)."""
        state = plan.state.copy()
        soles = dict(soles)
        out = StepCommand(state=state)
        if state.phase == capture_step.SWING:
            p_B, soles = self.swing_command(state, u, inputs, p_B, R_B, soles)
        elif plan.correction is not None:
            soles, out.zmp_reference, out.handover = self.landed_command(state, u, inputs, q, p_B, R_B, soles,
                                                                         plan.correction)
        out.p_B = p_B
        out.soles = self.lower_lifted_soles(plan.previous, state, u, plan.correction, soles)
        step = self._gains.step
        out.yield_fraction = capture_step.landing_yield(state, step.landing_yield, step.landing_yield_time)
        if out.yield_fraction > 0.0:
            out.yield_side = state.swing_side
            out.yield_at_once = capture_step.yields_at_once(state)
        following = self.following(state)
        if step.swing_feedforward and (state.phase == capture_step.SWING or following):
            out.feedforward_side = state.stance_side if following else state.swing_side
        return out

    # -- phase and records --------------------------------------------------------------------

    def advance(self, previous: CaptureStepState, inputs: StepInputs, u: dict, tilt, R_WB) -> CaptureStepState:
        """This tick's step state (``capture_step.update``); sets the support feet of every
        law in ``inputs`` and, once landed, the landed soles; at touchdown records it
        (:meth:`record`: ``R_WB`` the reference waist attitude, ``tilt`` the laws' waist
        correction phi, roll and pitch in rad)."""
        step_state = capture_step.update(self._gains, previous, inputs, u["com"], u["com_velocity"], self._period,
                                         self._robot)
        if step_state.phase == capture_step.IDLE:
            return step_state
        swing = step_state.swing_side
        landed = capture_step.landed(step_state)
        # a swing waiting to lift keeps its foot as a support foot of every law
        inputs.support[swing] = landed or capture_step.waiting_to_lift(step_state, self._gains)
        if landed:
            # the stance foot: after a follow-up step the crossed foot, which the supervisor
            # does not know as a support foot; during it, in the air
            inputs.support[step_state.stance_side] = not self.following(step_state)
            if previous.phase == capture_step.SWING or (previous.follow == 1 and step_state.follow == 2):
                self.record(step_state, u, inputs, rot_x(tilt[0]) @ rot_y(tilt[1]) @ R_WB)
            else:
                self._follow_loaded_soles(step_state, u)
                self._landed_soles(step_state, inputs)
        return step_state

    @staticmethod
    def following(step_state: CaptureStepState) -> bool:
        """A crossover's follow-up step swings the stance foot (within the landed phase)."""
        return step_state.phase == capture_step.LANDED and step_state.follow == 1

    def record(self, step_state: CaptureStepState, u: dict, inputs: StepInputs, R_B) -> None:
        """Records the touchdown: both soles where they really are (the stance sole may have
        slid while the body tipped about its edge), the commanded waist against the measured
        one, and the CoM's rest point; the landed soles go into ``inputs``."""
        g, robot = self._gains, self._robot
        swing, stance = step_state.swing_side, step_state.stance_side
        measured = u["sole_poses"]
        step_state.p_land[:2] = measured.position(swing)[:2]
        # after a follow-up step the stance is the crossed foot, already landed (not the
        # reference model's lifted free foot)
        z_stance = step_state.p_stance[2] if step_state.follow == 2 else inputs.p_WS[stance][2]
        step_state.p_stance = np.r_[measured.position(stance)[:2], z_stance]
        step_state.yaw_land = np.array([measured.yaw(swing), measured.yaw(stance)])
        self._landed_soles(step_state, inputs)
        R_meas = RotationMatrix(RollPitchYaw(u["waist_rpy"])).matrix()
        step_state.p_waist_land = np.asarray(u["p_waist"], float).copy()
        step_state.tilt_land = capture_step.rotation_vector(R_B @ R_meas.T)
        xi, _ = capture_step.capture_point(u["com"], u["com_velocity"], z_ground=step_state.p_land[2])
        step_state.com_rest = capture_step.rest_point(xi, inputs.p_WS, inputs.R_WS, g.step.rest_margin, robot)
        step_state.settle_fraction = capture_step.settle_fraction(step_state, g)
        step_state.settle_time = capture_step.settle_duration(
            step_state.com_rest, inputs.p_WS, inputs.R_WS, g.step.settle_time,
            g.step.settle_distance, step_state.settle_fraction, robot)
        step_state.waist_offset = u["p_waist"][:2] - u["com"][:2]
        step_state.crouch = capture_step.crouch_for_reach(
            inputs.p_WS, inputs.R_WS, float(u["p_waist"][2]) - min(p[2] for p in inputs.p_WS.values()),
            robot=robot, legs=self._legs)
        # ... but not so far that an ankle, with the waist upright at the end of its path,
        # stands at its pitch limit (the rear ankle of a long split stance)
        p_waist = np.r_[capture_step.settle_point(step_state.com_rest, inputs.p_WS, inputs.R_WS,
                                                  step_state.settle_fraction, robot) + step_state.waist_offset,
                        u["p_waist"][2]]
        step_state.crouch = capture_step.crouch_within_ankle_range(
            step_state.crouch, p_waist, rot_z(math.atan2(R_B[1, 0], R_B[0, 0])), inputs.p_WS, inputs.R_WS,
            self._ankle_pitch_range, g.step.ankle_margin, robot=robot, legs=self._legs)

    def _follow_loaded_soles(self, step_state: CaptureStepState, u: dict) -> None:
        """A loaded sole's recorded pose follows the measured one (time constant
        ``step.rest_time``): the legs do not push against where a foot really stands, and
        at the hand-over the stance is the one the supervisor measures."""
        a = self._period / self._gains.step.rest_time
        for side, p, k in ((step_state.swing_side, step_state.p_land, 0),
                           (step_state.stance_side, step_state.p_stance, 1)):
            if float(u[f"wrench_{side[0]}"][5]) > LOADED_SOLE:
                p[:2] += a * (u["sole_poses"].position(side)[:2] - p[:2])
                step_state.yaw_land[k] += a * (u["sole_poses"].yaw(side) - step_state.yaw_land[k])

    @staticmethod
    def _landed_soles(step_state: CaptureStepState, inputs: StepInputs) -> None:
        p_WS, R_WS = capture_step.landed_soles(step_state)
        inputs.p_WS.update(p_WS)
        inputs.R_WS.update(R_WS)

    def correction(self, step_state: CaptureStepState, p_WB_ref, inputs: StepInputs):
        """The landed map (R_c, p_c) from the reference world into the commanded one
        (``capture_step.landed_correction``)."""
        g = self._gains
        return capture_step.landed_correction(step_state, p_WB_ref, g.step.upright_time, g.step.rest_time,
                                              step_state.settle_time, inputs.p_WS, inputs.R_WS, self._robot)

    @staticmethod
    def landed_zmp_reference(previous: CaptureStepState, correction, zmp_ref, last_reference) -> np.ndarray:
        """The ZMP reference (W, m) the laws regulate to once landed: at touchdown the
        generator's ``zmp_ref`` mapped into W, then ``last_reference``, the static ZMP of the
        commanded stance computed last tick (:meth:`landed_command`)."""
        if previous.phase == capture_step.SWING:
            return capture_step.to_world(correction, np.r_[zmp_ref, 0.0])[:2]
        return last_reference.copy()

    # -- commands -----------------------------------------------------------------------------

    def swing_command(self, step_state: CaptureStepState, u: dict, inputs: StepInputs, p_B, R_B,
                      soles: dict):
        """(p_B, soles) during the swing: the waist crouched (and leaning, in a crossover),
        the swing sole on its path through the measured waist, its ankle within reach; or,
        waiting to lift, the stance sole pressed onto its ground."""
        g = self._gains
        swing = step_state.swing_side
        duration = capture_step.swing_duration(g, step_state.crossover)
        max_accel = g.step.crouch_max_accel
        planned = capture_step.swing_crouch(step_state, duration, g.step.crouch, max_accel)
        # from single support (from double support the lift gate has loaded the stance sole),
        # not in a crossover
        rate = 1.0 if step_state.double or step_state.crossover else capture_step.crouch_rate(
            float(inputs.wrench[step_state.stance_side][5]), self._weight, g.step.crouch_load, g.step.crouch_load_span)
        step_state.crouch_swing = capture_step.next_crouch(
            step_state.crouch_swing, planned, rate, capture_step.crouch_peak_speed(g.step.crouch, duration, max_accel),
            self._period)
        p_B = p_B - np.array([0.0, 0.0, step_state.crouch_swing])
        if step_state.crossover:
            stance = step_state.stance_side
            far = capture_step.crossover_reach_scale(step_state.p_land, inputs.p_WS[stance], inputs.R_WS[stance],
                                                     g.step.crossover_far, g.step.crossover_far_span)
            lean = g.step.crossover_lean + far * g.step.crossover_lean_far
            p_B = p_B + capture_step.crossover_lean(step_state, duration, lean)
        R_meas = RotationMatrix(RollPitchYaw(u["waist_rpy"])).matrix()
        R_target = soles[swing][1]
        apex = capture_step.swing_apex(step_state, g.step.swing_height, g.step.swing_height_side)
        p_target = capture_step.swing_position(step_state, duration, apex)
        p_hip = self._legs.hip_point(swing, u["p_waist"], R_meas)
        to_ankle = R_target @ np.array([0.0, 0.0, self._legs.ankle_height])
        # a crossover's sole keeps the line to the hip (docs/design_notes.md)
        top = math.inf if step_state.crossover else capture_step.swing_top(step_state, apex) + to_ankle[2]
        p_ankle = capture_step.within_reach(p_hip, p_target + to_ankle, self._leg_reach, top)
        if step_state.crossover:
            p_ankle = capture_step.within_hip_roll(p_hip, R_meas, p_ankle, self._hip_roll_range[swing])
        p_target = p_ankle - to_ankle
        if not capture_step.waiting_to_lift(step_state, g):
            soles[swing] = capture_step.through_measured_waist(p_B, R_B, u["p_waist"], R_meas, p_target, R_target)
        else:
            # the swing sole stays where the laws put it; the stance sole is pressed onto
            # its ground pose through the measured waist until it carries the lift load
            stance = step_state.stance_side
            p_ground = np.asarray(inputs.p_WS[stance], float) - np.array([0.0, 0.0, g.step.press])
            soles[stance] = capture_step.through_measured_waist(p_B, R_B, u["p_waist"], R_meas, p_ground,
                                                                inputs.R_WS[stance])
        return p_B, soles

    def landed_command(self, step_state: CaptureStepState, u: dict, inputs: StepInputs, q, p_B, R_B,
                       soles: dict, correction):
        """(soles, ZMP reference, hand-over) once landed: every sole through the landed map
        (the follow-up step's on its swing); the ZMP reference is the static ZMP of the
        commanded stance moved by the planned CoM acceleration; steers the handed-over
        stance's CoM (``step_state.waist_offset``). The hand-over is (q, CoM) in W on the
        tick it is published, else None."""
        g = self._gains
        # through the reference waist (not p_B): the ZMP control's (held) dp still moves
        # the waist against the feet
        R_c, p_c = correction
        soles = {s: (p_c + R_c @ p, R_c @ R) for s, (p, R) in soles.items()}
        if self.following(step_state):
            soles[step_state.stance_side] = self._follow_sole(step_state, u, p_B, R_B)
        # the split stance's legs move the CoM against the reference model's: the static
        # ZMP reference is the CoM of the commanded stance without the ZMP control's dp
        q_static = self._stance_configuration(q, R_B, soles)
        com = capture_step.to_world(correction, self._plant.CalcCenterOfMassPositionInWorld(self._plant_context))
        # ... moved by the planned CoM acceleration: the ZMP of the planned path
        accel = capture_step.landed_acceleration(step_state, g.step.rest_time, step_state.settle_time,
                                                 inputs.p_WS, inputs.R_WS, self._robot)
        omega2 = capture_step.GRAVITY / max(com[2] - step_state.p_stance[2], 0.1)
        zmp_reference = com[:2] - accel / omega2
        steering = step_state.t > g.step.reanchor_time - g.step.steer_window
        publishing = step_state.phase == capture_step.REANCHOR and step_state.reanchor_ticks == 0
        handover = None
        if steering or publishing:
            handover = self._anchor_configuration(q_static, correction, inputs)
        if steering:
            # bring the handed-over stance's CoM onto the line through the sole centres,
            # where the supervisor's reference will be: no r_ref against CoM error for the
            # generator to correct at once
            error = capture_step.off_segment(handover[1][:2], inputs.p_WS, inputs.R_WS, self._robot)
            step_state.waist_offset = step_state.waist_offset + (self._period / g.step.steer_time) * error
        return soles, zmp_reference, handover if publishing else None

    def _follow_sole(self, step_state: CaptureStepState, u: dict, p_B, R_B):
        """The follow-up step's sole (commanded world) on its swing (capture_step, rule 4b),
        commanded through the measured waist, its ankle within reach of the measured hip;
        its back-off grows as the measured crossed sole slides toward it."""
        g = self._gains
        side = step_state.stance_side
        R_meas = RotationMatrix(RollPitchYaw(u["waist_rpy"])).matrix()
        R_target = rot_z(step_state.yaw_land[1])
        crossed = step_state.swing_side
        measured = u["sole_poses"]
        step_state.follow_back = min(step_state.follow_back, capture_step.follow_back_off(
            side, step_state.follow_start, R_target,
            crossed, measured.position(crossed), rot_z(measured.yaw(crossed)), self._robot))
        follow = capture_step.follow_state(step_state)
        p_target = capture_step.swing_position(follow, g.step.swing_time, g.step.follow_height,
                                               soft=g.step.follow_soft_landing)
        to_ankle = R_target @ np.array([0.0, 0.0, self._legs.ankle_height])
        p_ankle = capture_step.within_reach(self._legs.hip_point(side, u["p_waist"], R_meas), p_target + to_ankle,
                                            self._leg_reach)
        return capture_step.through_measured_waist(p_B, R_B, u["p_waist"], R_meas, p_ankle - to_ankle, R_target)

    def _stance_configuration(self, q, R_B, soles) -> np.ndarray:
        """The reference model's q with the legs reaching ``soles`` from the reference waist
        (the commanded world); left in the reference plant's context."""
        q_static = q.copy()
        for s in SIDES:
            q_static[7:][self._leg_slices[s]] = self._legs.solve(s, q[4:7], R_B, *soles[s])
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
            q_W[7:][self._leg_slices[s]] = self._legs.solve(s, p_W, R_W, inputs.p_WS[s], inputs.R_WS[s])
        q_W[7:] = np.clip(q_W[7:], self._q_lower, self._q_upper)  # as the generator would, at once
        self._plant.SetPositions(self._plant_context, q_W)
        return q_W, self._plant.CalcCenterOfMassPositionInWorld(self._plant_context)

    def lower_lifted_soles(self, previous: CaptureStepState, step_state: CaptureStepState, u: dict, correction,
                           soles: dict) -> dict:
        """``soles`` (commanded world) with each sole the body's rocking has lifted lowered
        toward its ground along the commanded world's vertical (capture_step, rule 4); not
        the follow-up swing's. Records each sole's lowest height (``step_state.ground``)."""
        step_state.ground = capture_step.lowest_soles(previous, step_state, u["sole_poses"].heights())
        if correction is None:
            step_state.reach = np.zeros(2)
            return soles
        skip = step_state.stance_side if self.following(step_state) else None
        down = correction[0] @ np.array([0.0, 0.0, 1.0])
        lowered = {}
        for s, (p, R) in soles.items():
            k = capture_step.SIDE_INDEX[s]
            if s == skip:
                step_state.reach[k] = 0.0
                lowered[s] = (p, R)
                continue
            z = float(u["sole_poses"].position(s)[2])
            target = capture_step.reach_down(step_state, s, z, float(u[f"wrench_{s[0]}"][5]),
                                             self._gains.contact_force, self._gains.step.reach_down)
            step_state.reach[k] = capture_step.smooth_reach(step_state.reach[k], target, self._period,
                                                            self._gains.step.reach_time)
            lowered[s] = (p - step_state.reach[k] * down, R)
        return lowered
