"""FootStateSupervisor: the section III-B support-state machine as a Drake LeafSystem."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from models.robot_description import HUMANOID, RobotDescription
from systems.stepping import capture_step as capture
from systems.stepping.capture_step import SIDES, CaptureStepState, ReanchorRequest
from systems.supervision.command_governor import CommandGovernor, GovernorInputs, GovernorLimit
from systems.operator.joystick import TARGETS
from systems.scalar import any_nonzero
from systems.motion.rmc_motion_generator import ReferenceKinematics
from systems.sole_poses import SolePoses
from systems.supervision.foot_state_machine import (
    NUM_TWISTS,
    MachineState,
    SupervisorInputs,
    SupervisorParams,
    SupportState,
    SupervisorReason,
    TWIST_SIZE,
    step_machine,
    sole_centre,
    support_feet,
)


class FootStateSupervisor(LeafSystem):
    """Support states CS/LBS/LS/RBS/RS and transitions 1-10 of section III-B.

    A thin wrapper of ``systems.supervision.foot_state_machine.step_machine`` (see that
    module for the exact reading of the transitions): every ``period_sec`` a
    periodic discrete update reads the inputs, steps the machine and writes
    the discrete state; the output ports are the discrete state groups, so
    outputs never compute. Before the first tick the outputs hold the initial
    values (r_ref_initial, initial_state, zero twists, reason NONE).

    Transitions: CS -> LBS (1) / RBS (2) on the first foot z command (r_ref
    toward the left -> LBS, toward the right -> RBS); LBS -> LS (3) when r_ref
    is at the left sole centre, the ZMP is inside the left sole with margin,
    fz_r < force_threshold and the right-foot lift continues; LS: right foot
    free (4); LS -> LBS (5) on a right-foot down command with
    fz_r >= force_threshold; RBS -> RS (6), RS (7), RS -> RBS (8) mirrored;
    a foot z command shifts r_ref along the sole-centre segment (9);
    return_to_cs takes LBS / RBS to CS (10), refused in LS / RS.

    Input ports:
        operator_twists (36): operator twists [wx, wy, wz, vx, vy, vz]
            (rad/s, m/s) in W of head, right_hand, left_hand, torso,
            right_foot, left_foot, in that order.
        return_to_cs (1): > 0.5 while return to CS is requested.
        foot_normal_forces (2): measured [fz_l, fz_r] (N).
        zmp (2): measured ZMP [x, y] (m) in W.
        sole_poses (8): [x, y, z, yaw] of the left then the right sole frame
            in W (m, rad).
        capture_step_state (CaptureStepState.SIZE, optional): the step reflex's capture step
            (``CaptureStepState.to_vector``); while its phase is not idle the
            machine holds (reason CAPTURE_STEP).
        reference_kinematics (abstract, optional): the RMC generator's
            ``ReferenceKinematics`` (the reference model's waist, head, hand and sole
            poses); needed by the governor.
        momentum_at_limit (1, optional): the RMC's flag that its momentum term drives a
            joint into its limit; r_ref's shift is held meanwhile.
        twist_scale (6, optional): the RMC's joint-limit scale of each target's twist
            (TARGETS order, 1 = unlimited), for the reason.
        reanchor (``ReanchorRequest.size_for(robot.num_positions)``, optional): a
            ``capture_step.ReanchorRequest``, the stabilizer's
            capture step stance; when the count goes up the machine goes to
            LBS or RBS (the foot nearer that CoM) with r_ref at that CoM,
            projected onto the new sole segment (both feet are down).

    Output ports:
        support_state (1): SupportState value (CS=0, LBS=1, LS=2, RBS=3, RS=4).
        r_ref (3): CoM reference (m) in W.
        gated_twists (36): operator twists with the support feet zeroed
            (same layout as operator_twists).
        support_feet (2): [left, right], 1.0 = support foot, 0.0 = free.
        reason (1): SupervisorReason value of the last tick (0 = NONE); its
            text is ``REASON_TEXT``.
        balance_factor (1): the governor's upper-body speed factor in [0, 1]
            (1 without a governor).

    Command governor (beyond the paper; ``systems/supervision/command_governor.py``): when one is
    given, every tick's gated twists pass its walls (torso and head attitude, hand
    reach and body clearance, the free foot's workspace, tilt and ground clearance, an
    unexpected contact of the free foot, the upper body slowed near the polygon's
    edge) before they leave on ``gated_twists``; and while the RMC reports that its
    momentum term drives a joint into its limit (``momentum_at_limit``: a support leg's
    hip roll, after a torso roll, as the CoM shifts onto that foot), r_ref's shift is held
    in CS and xBS and the reason asks for the torso back; the reason names the wall that held
    when the machine has none of its own. The RMC's ``twist_scale`` (the joint-limit
    saturation inside its solve) is reported the same way. A free foot held after an
    unexpected contact gets no touchdown (Transitions 5, 8 need a down command).

    While a capture step swings a foot, ``support_state`` names the foot that carries
    the robot (LS / RS); the machine's own state (and ``support_feet``) is held until the
    stabilizer hands the new stance over, since the stabilizer owns the legs meanwhile.

    The tick also runs as a forced discrete update, so
    ``CalcForcedDiscreteVariableUpdate`` steps the machine once (by
    ``period_sec``) without a Simulator.

    Discrete state groups: the five outputs above, plus ``segment``
    [s, initialised] (s: r_ref's parameter on the segment from the left (0)
    to the right (1) sole centre; initialised: 0.0 before the first tick).
    """

    def __init__(self, params: SupervisorParams, r_ref_initial,
                 initial_state: SupportState | None = None, period_sec: float = 0.005,
                 governor: CommandGovernor | None = None, *, max_linear_speed: float = 0.05,
                 robot: RobotDescription = HUMANOID):
        """
        Args:
            params: thresholds and speeds of the machine.
            r_ref_initial: (3,) initial CoM reference (m) in W; z is held, xy
                are projected onto the sole-centre segment at the first tick.
            initial_state: initial support state (None: ``params.initial_state``).
            period_sec: update period (s).
            governor: the command governor (None: commands pass as the machine gates them).
            max_linear_speed: m/s of a full lever (the input device's): it normalises a
                foot's z command (Transition 9) and is the governor's walls' full speed.
            robot: the robot description (its sole polygons, its generalized positions
                in the ``reanchor`` request).
        """
        super().__init__()
        self._params = params
        self._robot = robot
        self._max_linear_speed = float(max_linear_speed)
        if initial_state is None:
            initial_state = SupportState[params.initial_state]
        self._governor = governor
        self._period_sec = float(period_sec)
        initial_state = SupportState(initial_state)
        r_ref_initial = np.asarray(r_ref_initial, dtype=float).reshape(3)

        self._operator_twists_port = self.DeclareVectorInputPort(
            name="operator_twists", size=NUM_TWISTS)
        self._return_to_cs_port = self.DeclareVectorInputPort(name="return_to_cs", size=1)
        self._foot_normal_forces_port = self.DeclareVectorInputPort(
            name="foot_normal_forces", size=2)
        self._zmp_port = self.DeclareVectorInputPort(name="zmp", size=2)
        self._sole_poses_port = self.DeclareVectorInputPort(name="sole_poses", size=SolePoses.SIZE)
        self._reanchor_port = self.DeclareVectorInputPort(
            name="reanchor", size=ReanchorRequest.size_for(robot.num_positions))
        self._capture_step_port = self.DeclareVectorInputPort(name="capture_step_state",
                                                              size=CaptureStepState.SIZE)
        self._reference_kinematics_port = self.DeclareAbstractInputPort(
            name="reference_kinematics", model_value=AbstractValue.Make(ReferenceKinematics()))
        self._twist_scale_port = self.DeclareVectorInputPort(name="twist_scale", size=len(TARGETS))
        self._momentum_at_limit_port = self.DeclareVectorInputPort(name="momentum_at_limit", size=1)

        left_support, right_support = support_feet(initial_state)
        self._support_state_index = self.DeclareDiscreteState(
            BasicVector([float(initial_state)]))
        self._r_ref_index = self.DeclareDiscreteState(BasicVector(r_ref_initial))
        self._gated_twists_index = self.DeclareDiscreteState(NUM_TWISTS)
        self._support_feet_index = self.DeclareDiscreteState(
            BasicVector([float(left_support), float(right_support)]))
        self._reason_index = self.DeclareDiscreteState(
            BasicVector([float(SupervisorReason.NONE)]))
        self._segment_index = self.DeclareDiscreteState(BasicVector([np.nan, 0.0]))
        self._reanchor_count_index = self.DeclareDiscreteState(1)
        self._machine_state_index = self.DeclareDiscreteState(BasicVector([float(initial_state)]))
        self._balance_factor_index = self.DeclareDiscreteState(BasicVector([1.0]))

        self._support_state_port = self.DeclareStateOutputPort(
            "support_state", self._support_state_index)
        self._r_ref_port = self.DeclareStateOutputPort("r_ref", self._r_ref_index)
        self._gated_twists_port = self.DeclareStateOutputPort(
            "gated_twists", self._gated_twists_index)
        self._support_feet_port = self.DeclareStateOutputPort(
            "support_feet", self._support_feet_index)
        self._reason_port = self.DeclareStateOutputPort("reason", self._reason_index)
        self._balance_factor_port = self.DeclareStateOutputPort(
            "balance_factor", self._balance_factor_index)

        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._period_sec, offset_sec=0.0, update=self._update)
        # The same tick on demand (CalcForcedDiscreteVariableUpdate), for
        # stepping the supervisor outside a Simulator.
        self.DeclareForcedDiscreteUpdateEvent(self._update)

    def _update(self, context, discrete_state):
        """Steps the machine with this tick's inputs and writes every state group."""
        s, initialised = context.get_discrete_state(self._segment_index).value()
        machine = MachineState(
            state=SupportState(int(round(
                context.get_discrete_state(self._machine_state_index).value()[0]))),
            s=float(s),
            r_ref=np.array(context.get_discrete_state(self._r_ref_index).value()),
            initialised=bool(initialised > 0.5))
        left_sole, right_sole = _sole_poses(self._sole_poses_port.Eval(context))
        if self._reanchor_port.HasValue(context):
            packed = self._reanchor_port.Eval(context)
            adopted = context.get_discrete_state(self._reanchor_count_index).value()[0]
            if packed[_REANCHOR_COUNT] > adopted:
                request = ReanchorRequest.from_vector(packed)
                # a capture step moved the feet: both are down; r_ref stays where the CoM is
                # (xBS holds it anywhere on the segment, CS would move it to the middle), the
                # designated support being the nearer foot
                machine = MachineState(state=self._nearer_support(request.com, left_sole, right_sole),
                                       s=np.nan, r_ref=request.com.copy(), initialised=False)
                discrete_state.set_value(self._reanchor_count_index, [float(request.count)])
        forces = self._foot_normal_forces_port.Eval(context)
        capture_step, capture_swing = (
            _capture_step_status(self._capture_step_port.Eval(context))
            if self._capture_step_port.HasValue(context) else (False, ""))
        inputs = SupervisorInputs(
            twists=self._operator_twists_port.Eval(context),
            return_to_cs=bool(self._return_to_cs_port.Eval(context)[0] > 0.5),
            fz_l=forces[0], fz_r=forces[1],
            zmp=self._zmp_port.Eval(context),
            left_sole=left_sole, right_sole=right_sole,
            capture_step=capture_step, capture_swing=capture_swing,
            com_shift_held=bool(self._momentum_at_limit_port.HasValue(context)
                                and self._momentum_at_limit_port.Eval(context)[0] > 0.5))
        machine, outputs = step_machine(self._params, machine, inputs, self._period_sec,
                                        max_linear_speed=self._max_linear_speed, robot=self._robot)
        twists, reason = outputs.gated_twists, outputs.reason
        if self._governor is not None and self._reference_kinematics_port.HasValue(context):
            governed = self._govern(context, machine.state, inputs, twists)
            twists = governed.twists
            discrete_state.set_value(self._balance_factor_index, [governed.balance_factor])
            if reason == SupervisorReason.NONE:
                reason = _governor_reason(governed.limits)
        if reason == SupervisorReason.NONE and self._twist_scale_port.HasValue(context):
            scale = self._twist_scale_port.Eval(context).tolist()
            if any(scale[i] < 0.999 and any_nonzero(twists[TWIST_SIZE * i:TWIST_SIZE * (i + 1)])
                   for i in range(len(scale))):
                reason = SupervisorReason.JOINT_LIMIT

        discrete_state.set_value(self._support_state_index, [float(outputs.state)])
        discrete_state.set_value(self._machine_state_index, [float(machine.state)])
        discrete_state.set_value(self._r_ref_index, outputs.r_ref)
        discrete_state.set_value(self._gated_twists_index, twists)
        discrete_state.set_value(
            self._support_feet_index,
            [float(outputs.left_is_support), float(outputs.right_is_support)])
        discrete_state.set_value(self._reason_index, [float(reason)])
        discrete_state.set_value(self._segment_index, [machine.s, 1.0])

    def _govern(self, context, state: SupportState, inputs: SupervisorInputs, twists):
        kin = self._reference_kinematics_port.Eval(context)
        free = {SupportState.LS: "right", SupportState.RS: "left"}.get(state)
        support = tuple(side for side in ("left", "right") if side != free)
        governor_inputs = GovernorInputs(
            X_WB=kin.X_WB, X_WHead=kin.X_WHead, X_WHand=kin.X_WHands, X_WSole=kin.X_WSoles,
            free_foot=free, support_feet=support,
            measured_soles={"left": inputs.left_sole, "right": inputs.right_sole},
            fz={"left": float(inputs.fz_l), "right": float(inputs.fz_r)}, zmp=inputs.zmp,
            capture_step=inputs.capture_step, max_linear_speed=self._max_linear_speed,
            zmp_margin=self._params.zmp_margin)
        previous = float(context.get_discrete_state(self._balance_factor_index).value()[0])
        return self._governor.apply(twists, governor_inputs, previous)

    def _nearer_support(self, com, left_sole, right_sole) -> SupportState:
        c_l = sole_centre(left_sole, "left", self._robot)
        c_r = sole_centre(right_sole, "right", self._robot)
        nearer_left = np.hypot(*(com[:2] - c_l)) <= np.hypot(*(com[:2] - c_r))
        return SupportState.LBS if nearer_left else SupportState.RBS

    def get_reference_kinematics_input_port(self):
        """Input port reference_kinematics (abstract ReferenceKinematics, optional)."""
        return self._reference_kinematics_port

    def get_momentum_at_limit_input_port(self):
        """Input port momentum_at_limit (1, optional: > 0.5 holds r_ref's shift)."""
        return self._momentum_at_limit_port

    def get_twist_scale_input_port(self):
        """Input port twist_scale (6, optional: the RMC's joint-limit scales)."""
        return self._twist_scale_port

    def get_balance_factor_output_port(self):
        """Output port balance_factor (1: the governor's upper-body speed factor)."""
        return self._balance_factor_port

    def get_operator_twists_input_port(self):
        """Input port operator_twists (36; rad/s, m/s)."""
        return self._operator_twists_port

    def get_return_to_cs_input_port(self):
        """Input port return_to_cs (1; > 0.5 = requested)."""
        return self._return_to_cs_port

    def get_foot_normal_forces_input_port(self):
        """Input port foot_normal_forces (2: [fz_l, fz_r], N)."""
        return self._foot_normal_forces_port

    def get_zmp_input_port(self):
        """Input port zmp (2: [x, y], m, W)."""
        return self._zmp_port

    def get_sole_poses_input_port(self):
        """Input port sole_poses (8: left then right [x, y, z, yaw], m, rad, W)."""
        return self._sole_poses_port

    @property
    def robot(self) -> RobotDescription:
        """The robot description the machine measures the soles of."""
        return self._robot

    def get_capture_step_state_input_port(self):
        """Input port capture_step_state (CaptureStepState.SIZE, optional: the step reflex's capture step)."""
        return self._capture_step_port

    def get_reanchor_input_port(self):
        """Input port reanchor (optional: a ``capture_step.ReanchorRequest`` vector)."""
        return self._reanchor_port

    def get_support_state_output_port(self):
        """Output port support_state (1: SupportState value)."""
        return self._support_state_port

    def get_r_ref_output_port(self):
        """Output port r_ref (3, m, W)."""
        return self._r_ref_port

    def get_gated_twists_output_port(self):
        """Output port gated_twists (36; rad/s, m/s)."""
        return self._gated_twists_port

    def get_support_feet_output_port(self):
        """Output port support_feet (2: [left, right], 1.0 = support)."""
        return self._support_feet_port

    def get_reason_output_port(self):
        """Output port reason (1: SupervisorReason value)."""
        return self._reason_port


#: The governor's walls as reasons, strongest first (the first that held is reported).
_GOVERNOR_REASONS = (
    (GovernorLimit.FOOT_UNEXPECTED_CONTACT, SupervisorReason.FREE_FOOT_UNEXPECTED_CONTACT),
    (GovernorLimit.FOOT_CORNER_CLEARANCE, SupervisorReason.FREE_FOOT_GROUND_CLEARANCE),
    (GovernorLimit.FOOT_LEVELLING, SupervisorReason.FREE_FOOT_LEVELLED_TO_LAND),
    (GovernorLimit.ZMP_NEAR_EDGE, SupervisorReason.UPPER_BODY_SLOWED_ZMP_NEAR_EDGE),
    (GovernorLimit.TORSO_ATTITUDE, SupervisorReason.TORSO_ATTITUDE_LIMIT),
    (GovernorLimit.FOOT_TILT, SupervisorReason.FREE_FOOT_TILT_LIMIT),
    (GovernorLimit.FOOT_WORKSPACE, SupervisorReason.FREE_FOOT_WORKSPACE_LIMIT),
    (GovernorLimit.HAND_BODY, SupervisorReason.HAND_BODY_LIMIT),
    (GovernorLimit.HAND_REACH, SupervisorReason.HAND_REACH_LIMIT),
    (GovernorLimit.HEAD_ATTITUDE, SupervisorReason.HEAD_ATTITUDE_LIMIT),
)


_LEFT_POSE, _RIGHT_POSE = slice(0, 4), slice(4, 8)
_STEP_COLUMNS = tuple(CaptureStepState.column(name) for name in ("phase", "side", "follow"))
_REANCHOR_COUNT = ReanchorRequest.column("count")


def _governor_reason(limits) -> SupervisorReason:
    held = {limit for limit, _, _ in limits}
    for limit, reason in _GOVERNOR_REASONS:
        if limit in held:
            return reason
    return SupervisorReason.NONE


def _sole_poses(packed) -> tuple[np.ndarray, np.ndarray]:
    """The left and the right sole's [x, y, z (m), yaw (rad)] from a ``SolePoses`` vector
    (laid out left pose, then right pose)."""
    return packed[_LEFT_POSE].copy(), packed[_RIGHT_POSE].copy()


def _capture_step_status(packed) -> tuple[bool, str]:
    """From a ``CaptureStepState`` vector: whether a capture step is under way (its phase
    is not idle), and the foot it swings now ("" when none): the step's swing foot in its
    swing phase, the stance foot during a crossover's follow-up swing."""
    phase, side, follow = (int(round(float(packed[column]))) for column in _STEP_COLUMNS)
    if phase == capture.SWING:
        return True, SIDES[side]
    if phase == capture.LANDED and follow == 1:
        return True, capture.other_side(SIDES[side])
    return phase != capture.IDLE, ""
