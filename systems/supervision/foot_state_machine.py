"""Support-state machine of section III-B (foot operation autonomy), plain numpy.

The machine owns the CoM reference ``r_ref`` and gates the operator's foot
commands. It implements this reading of section III-B (the README's "Reading of the
paper"):

* States (``SupportState``): CS (both feet support, r_ref at the middle of the
  segment between the sole centres), LBS / RBS (both feet down, the left /
  right foot is the designated support, r_ref anywhere on the segment), LS / RS
  (only the left / right foot supports, the other foot is free).
* r_ref lies on the segment from the left sole centre (segment parameter
  ``s = 0``) to the right sole centre (``s = 1``); the machine stores ``s`` and
  the segment's endpoints follow the measured sole centres. r_ref z is held at
  its initial value. r_ref moves at a bounded speed and never jumps.
* Transition 9: a foot's z command moves r_ref along the segment at
  ``com_shift_speed * |v_z| / max_linear_speed`` (at most ``com_shift_speed``):
  pressing a foot down (v_z < 0) moves r_ref toward that foot, lifting it
  (v_z > 0) moves r_ref toward the other foot.
* Transitions 1, 2: in CS the first foot z command picks the side: a motion of
  r_ref toward the left (left press-down or right lift) gives LBS, toward the
  right (right press-down or left lift) gives RBS.
* Transitions 3, 6: LBS -> LS only when r_ref is at the left sole centre
  (within ``centre_tolerance``), the measured ZMP is inside the left sole
  polygon by ``zmp_margin``, ``fz_r < force_threshold`` and the right-foot lift
  command continues; mirrored for RBS -> RS.
* Transitions 4, 7: in LS / RS the free foot's six twist components pass
  through; r_ref converges to (and stays at) the support sole centre.
* Transitions 5, 8: LS -> LBS when the right foot is commanded down and
  ``fz_r >= force_threshold``; mirrored for RS -> RBS.
* Landing (not in the paper): in LS / RS, once the free sole is less than
  ``landing_height`` above the support sole (measured), its downward speed is
  limited to ``landing_speed``. With position-controlled legs on stiff ground a
  foot arriving at the operator's full 5 cm/s loads about 200 N in the first
  5 ms tick and bounces off again after Transition 5; at 5 mm/s the foot
  settles on the ground (hrpsys-base's landing phase does the same). The band is
  measured from the support sole's height: on uneven ground, ground under the free
  foot that is higher than the support sole by more than ``landing_height`` is met
  at the operator's speed.
* Foot clearance (not in the paper): in LS / RS the component of the free foot's
  horizontal velocity that would bring its sole polygon closer than
  ``foot_clearance`` to the support sole's is removed (the motion along and away
  from the support foot passes; 0 switches it off). The model's feet collide only
  with the ground, and a real free foot would kick the support foot.
* Transition 10: ``return_to_cs`` takes xBS to CS at once, after which r_ref
  moves back to ``s = 0.5`` at ``com_shift_speed``; while it is requested,
  foot commands are ignored. From LS / RS it is refused until touchdown.
* A support foot's twist output is always zero: in CS and xBS both feet are
  support (their x/y/rotation commands are refused, their z commands only move
  r_ref; a lift of the designated support foot in xBS is reported as refused,
  the route to lifting it is return to CS); in xS the support foot's commands
  are refused. Head, hands and torso twists pass through unchanged.

One ``SupervisorReason`` per tick, the most relevant first: a refused or
active return to CS, then why a lift waits (r_ref not at the centre, then ZMP,
then load), then refused support-foot commands.

Within one tick the machine first takes at most one transition (using the
r_ref already moved by this tick's command and this tick's measurements),
then gates the twists with the state after the transition. Measurements that
are NaN never satisfy a condition: a NaN force counts as loaded for a lift and
as unloaded for a touchdown, a NaN ZMP as outside the sole.

Twists are 6-vectors ``[wx, wy, wz, vx, vy, vz]`` (rad/s, m/s) in W, stacked
in the order of ``TARGETS`` into a 36-vector. Sole poses are 4-vectors
``[x, y, z, yaw]`` (m, rad) in W of the sole frames (origin on the sole
surface below the ankle, x forward, y left); soles are assumed flat. The sole polygons
are the robot description's (``robot``, default the project's model).
"""


import dataclasses
import enum
import math

import numpy as np

from models.robot_description import HUMANOID, RobotDescription
from systems.operator.joystick import TARGETS  # target points in the order of the stacked twist vector
from systems.zmp import sole_polygon_in_world
from systems.scalar import clamp



TWIST_SIZE = 6
NUM_TWISTS = TWIST_SIZE * len(TARGETS)
VZ = 5
"""Index of the linear z velocity inside one twist [wx, wy, wz, vx, vy, vz]."""

SOLE_X_RANGE = HUMANOID.sole_x
"""The project's model's sole polygon x range about the ankle in the sole frame (m), both feet."""
SOLE_Y_RANGE = HUMANOID.sole_y
"""The project's model's sole polygon y range about the ankle in the sole frame (m), per foot."""


class SupportState(enum.IntEnum):
    """CoM and feet-ground contact states of section III-B (Fig. 4)."""

    CS = 0
    LBS = 1
    LS = 2
    RBS = 3
    RS = 4


class SupervisorReason(enum.IntEnum):
    """Why a command is held or refused on a tick (NONE: nothing held)."""

    NONE = 0
    LIFT_WAITS_R_REF_NOT_AT_LEFT_CENTRE = 1
    LIFT_WAITS_R_REF_NOT_AT_RIGHT_CENTRE = 2
    LIFT_WAITS_ZMP_OUTSIDE_LEFT_SOLE = 3
    LIFT_WAITS_ZMP_OUTSIDE_RIGHT_SOLE = 4
    LIFT_WAITS_RIGHT_FOOT_LOADED = 5
    LIFT_WAITS_LEFT_FOOT_LOADED = 6
    LEFT_FOOT_MOTION_REFUSED_BOTH_SUPPORT = 7
    RIGHT_FOOT_MOTION_REFUSED_BOTH_SUPPORT = 8
    LEFT_SUPPORT_FOOT_COMMAND_REFUSED = 9
    RIGHT_SUPPORT_FOOT_COMMAND_REFUSED = 10
    LEFT_LIFT_REFUSED_LEFT_IS_SUPPORT = 11
    RIGHT_LIFT_REFUSED_RIGHT_IS_SUPPORT = 12
    RETURN_TO_CS_REFUSED_RIGHT_FREE = 13
    RETURN_TO_CS_REFUSED_LEFT_FREE = 14
    FOOT_COMMANDS_IGNORED_RETURNING_TO_CS = 15
    FOOT_Z_COMMANDS_CANCEL = 16
    FREE_FOOT_LANDING = 17
    FREE_FOOT_CLEARANCE = 18
    CAPTURE_STEP = 19
    TORSO_ATTITUDE_LIMIT = 20
    HEAD_ATTITUDE_LIMIT = 21
    HAND_REACH_LIMIT = 22
    HAND_BODY_LIMIT = 23
    FREE_FOOT_WORKSPACE_LIMIT = 24
    FREE_FOOT_TILT_LIMIT = 25
    FREE_FOOT_GROUND_CLEARANCE = 26
    FREE_FOOT_UNEXPECTED_CONTACT = 27
    UPPER_BODY_SLOWED_ZMP_NEAR_EDGE = 28
    JOINT_LIMIT = 29
    FREE_FOOT_LEVELLED_TO_LAND = 30
    COM_SHIFT_HELD_JOINT_LIMIT = 31


_R = SupervisorReason
REASON_TEXT = {
    _R.NONE: "",
    _R.LIFT_WAITS_R_REF_NOT_AT_LEFT_CENTRE: "lift waits: r_ref not yet at left sole centre",
    _R.LIFT_WAITS_R_REF_NOT_AT_RIGHT_CENTRE: "lift waits: r_ref not yet at right sole centre",
    _R.LIFT_WAITS_ZMP_OUTSIDE_LEFT_SOLE: "lift waits: ZMP outside left sole margin",
    _R.LIFT_WAITS_ZMP_OUTSIDE_RIGHT_SOLE: "lift waits: ZMP outside right sole margin",
    _R.LIFT_WAITS_RIGHT_FOOT_LOADED: "lift waits: right foot still loaded",
    _R.LIFT_WAITS_LEFT_FOOT_LOADED: "lift waits: left foot still loaded",
    _R.LEFT_FOOT_MOTION_REFUSED_BOTH_SUPPORT:
        "left foot x/y/rotation command refused: both feet are support",
    _R.RIGHT_FOOT_MOTION_REFUSED_BOTH_SUPPORT:
        "right foot x/y/rotation command refused: both feet are support",
    _R.LEFT_SUPPORT_FOOT_COMMAND_REFUSED:
        "left foot command refused: left foot is the support in LS",
    _R.RIGHT_SUPPORT_FOOT_COMMAND_REFUSED:
        "right foot command refused: right foot is the support in RS",
    _R.LEFT_LIFT_REFUSED_LEFT_IS_SUPPORT:
        "left foot lift refused: left foot is the support in LBS (r_ref shifts only);"
        " return to CS first",
    _R.RIGHT_LIFT_REFUSED_RIGHT_IS_SUPPORT:
        "right foot lift refused: right foot is the support in RBS (r_ref shifts only);"
        " return to CS first",
    _R.RETURN_TO_CS_REFUSED_RIGHT_FREE:
        "return to CS refused: right foot is free; put it down first",
    _R.RETURN_TO_CS_REFUSED_LEFT_FREE:
        "return to CS refused: left foot is free; put it down first",
    _R.FOOT_COMMANDS_IGNORED_RETURNING_TO_CS: "foot commands ignored: return to CS requested",
    _R.FOOT_Z_COMMANDS_CANCEL: "foot z commands cancel: no support side chosen",
    _R.FREE_FOOT_LANDING: "touchdown: free foot slowed to the landing speed near the ground",
    _R.FREE_FOOT_CLEARANCE: "free foot held off the support foot: closer motion refused",
    _R.CAPTURE_STEP: "capture step: foot commands and r_ref held until the stabilizer hands over the new stance",
    _R.TORSO_ATTITUDE_LIMIT: "torso command slowed: waist attitude at its range (governor.torso_*)",
    _R.HEAD_ATTITUDE_LIMIT: "head command slowed: head attitude at its range (governor.head_*)",
    _R.HAND_REACH_LIMIT: "hand command slowed: hand at the edge of its reach (governor.hand_reach)",
    _R.HAND_BODY_LIMIT: "hand command slowed: hand near the body (governor.hand_body_clearance)",
    _R.FREE_FOOT_WORKSPACE_LIMIT:
        "free foot command slowed: at the edge of its workspace around the support foot (governor.foot_x/y/max_height)",
    _R.FREE_FOOT_TILT_LIMIT: "free foot rotation slowed: tilt or yaw at its range (governor.foot_tilt/foot_yaw)",
    _R.FREE_FOOT_GROUND_CLEARANCE:
        "free foot held above the ground: a sole corner at its clearance; level the sole to land"
        " (governor.foot_corner_clearance)",
    _R.FREE_FOOT_UNEXPECTED_CONTACT:
        "free foot held: it met something without a down command; not a touchdown (governor.contact_force)",
    _R.UPPER_BODY_SLOWED_ZMP_NEAR_EDGE:
        "upper-body command slowed: ZMP near the support polygon's edge (governor.zmp_slow_band)",
    _R.FREE_FOOT_LEVELLED_TO_LAND:
        "free foot turned level before it lands: its rotation command is replaced (governor.landing_level_rate)",
    _R.COM_SHIFT_HELD_JOINT_LIMIT:
        "CoM shift held: a leg joint is at its limit; turn the torso back toward upright",
    _R.JOINT_LIMIT: "command slowed: a joint nears its position or speed limit (rmc.joint_margin)",
}
"""Human-readable text of each reason, as stored in logs ("" for NONE)."""


@dataclasses.dataclass
class SupervisorParams:
    """Thresholds and speeds of the supervisor (the scenario's ``supervisor`` fields).

    Attributes:
        force_threshold: normal force (N, > 0) from which a foot counts as
            loaded; a lift needs the lifted foot below it, a touchdown reaches it.
        zmp_margin: distance (m, in [0, half the sole's width)) the measured ZMP must
            keep inside the support sole's polygon before the other foot may lift
            (checked against the project's model's sole when constructed, against the
            scenario's robot's by :meth:`validate`).
        com_shift_speed: speed (m/s, > 0) of r_ref along the segment at a full
            foot z command (Transition 9) and when returning to CS.
        centre_tolerance: distance (m, > 0) within which r_ref is "at" a sole
            centre.
        command_deadband: magnitude (m/s or rad/s, in [0, 0.01)) at or below which
            a twist component counts as no command.
        landing_speed: largest downward speed (m/s, > 0) of a free foot less
            than ``landing_height`` above the support sole.
        landing_height: height (m, >= 0; 0 switches the limit off) of the free
            sole above the support sole below which ``landing_speed`` applies.
        foot_clearance: least horizontal distance (m, >= 0; 0 switches the limit
            off) between the free and the support sole polygons that an operator
            command may reduce.
        initial_state: the support state at t = 0, a :class:`SupportState` name.

    Raises:
        ValueError: naming the field and its allowed range (:meth:`validate`).
    """

    force_threshold: float = 50.0
    zmp_margin: float = 0.01
    com_shift_speed: float = 0.03
    centre_tolerance: float = 0.002
    command_deadband: float = 1e-4
    landing_speed: float = 0.005
    landing_height: float = 0.005
    foot_clearance: float = 0.01
    initial_state: str = "CS"

    def __post_init__(self):
        self.validate()

    def validate(self, prefix: str = "supervisor", robot: RobotDescription = HUMANOID) -> None:
        """Raises ValueError naming the field and what is allowed (``zmp_margin``: within
        half of ``robot``'s sole width)."""
        half_sole_width = 0.5 * (robot.sole_y["left"][1] - robot.sole_y["left"][0])
        for name, low, high, unit, low_inclusive in (
                ("force_threshold", 0.0, math.inf, "N", False),
                ("zmp_margin", 0.0, half_sole_width, "m", True),
                ("com_shift_speed", 0.0, math.inf, "m/s", False),
                ("centre_tolerance", 0.0, math.inf, "m", False),
                ("command_deadband", 0.0, 0.01, "m/s", True),
                ("landing_speed", 0.0, math.inf, "m/s", False),
                ("landing_height", 0.0, math.inf, "m", True),
                ("foot_clearance", 0.0, math.inf, "m", True)):
            value = float(getattr(self, name))
            ok_low = value >= low if low_inclusive else value > low
            if not (ok_low and value < high and math.isfinite(value)):
                bracket = "[" if low_inclusive else "("
                raise ValueError(f"{prefix}.{name}: {value!r} is not allowed; must be in "
                                 f"{bracket}{low:g}, {high:g}) {unit}")
        if self.initial_state not in SupportState.__members__:
            raise ValueError(f"{prefix}.initial_state: {self.initial_state!r} is not allowed; must be one of "
                             f"{', '.join(SupportState.__members__)}")


@dataclasses.dataclass
class SupervisorInputs:
    """Measurements and operator commands of one tick.

    Attributes:
        twists: (36,) operator twists of the targets, in ``TARGETS`` order,
            each [wx, wy, wz, vx, vy, vz] (rad/s, m/s) in W.
        return_to_cs: True while the operator requests return to CS.
        fz_l: measured normal force of the left foot (N).
        fz_r: measured normal force of the right foot (N).
        zmp: (2,) measured ZMP x, y (m) in W.
        left_sole: (4,) left sole pose [x, y, z, yaw] (m, rad) in W.
        right_sole: (4,) right sole pose [x, y, z, yaw] (m, rad) in W.
        capture_step: True while the stabilizer's capture step moves the feet
            (from its trigger to its hand-over): the machine holds its state and
            r_ref and passes no foot command.
        com_shift_held: True while the RMC's momentum term drives a joint into its
            limit (a support leg's hip roll after a torso roll): in CS and xBS r_ref
            (s) stays where it is, and the reason says why.
        capture_swing: the foot a capture step swings now ("left" / "right"), ""
            when none: the tick's output state then names the foot that carries the
            robot (RS / LS) while the machine's own state is held.
    """

    twists: np.ndarray
    return_to_cs: bool
    fz_l: float
    fz_r: float
    zmp: np.ndarray
    left_sole: np.ndarray
    right_sole: np.ndarray
    capture_step: bool = False
    capture_swing: str = ""
    com_shift_held: bool = False


@dataclasses.dataclass
class MachineState:
    """Explicit state of the machine.

    Attributes:
        state: current support state.
        s: segment parameter in [0, 1] (0 at the left sole centre, 1 at the
            right); meaningless until ``initialised``.
        r_ref: (3,) CoM reference (m) in W; z is held, xy are recomputed from
            ``s`` and the sole centres each tick.
        initialised: False until the first tick, which sets ``s`` by projecting
            r_ref's xy onto the measured segment (the support end in LS / RS).
    """

    state: SupportState
    s: float
    r_ref: np.ndarray
    initialised: bool


@dataclasses.dataclass
class SupervisorOutputs:
    """Result of one tick.

    Attributes:
        state: support state after this tick.
        r_ref: (3,) CoM reference (m) in W.
        gated_twists: (36,) twists with support feet zeroed (``TARGETS`` order).
        left_is_support, right_is_support: support flags after this tick.
        reason: the most relevant reason a command is held or refused.
        detail: ``REASON_TEXT[reason]``, with measured numbers where useful.
    """

    state: SupportState
    r_ref: np.ndarray
    gated_twists: np.ndarray
    left_is_support: bool
    right_is_support: bool
    reason: SupervisorReason
    detail: str


@dataclasses.dataclass(frozen=True)
class _Side:
    """Per-state roles: which foot supports, which one may be free."""

    support: str
    other: str
    end: float  # segment parameter of the support sole centre
    boundary: SupportState
    single: SupportState


_LEFT_SIDE = _Side("left", "right", 0.0, SupportState.LBS, SupportState.LS)
_RIGHT_SIDE = _Side("right", "left", 1.0, SupportState.RBS, SupportState.RS)
_SIDE_OF = {SupportState.LBS: _LEFT_SIDE, SupportState.LS: _LEFT_SIDE,
            SupportState.RBS: _RIGHT_SIDE, SupportState.RS: _RIGHT_SIDE}
_FOOT_SLICE = {foot: slice(TWIST_SIZE * TARGETS.index(f"{foot}_foot"),
                           TWIST_SIZE * (TARGETS.index(f"{foot}_foot") + 1))
               for foot in ("left", "right")}
_MIN_SEGMENT_LENGTH = 1e-9  # m; shorter segments are treated as a point


def support_feet(state: SupportState) -> tuple[bool, bool]:
    """Returns (left_is_support, right_is_support) of a support state."""
    return (state != SupportState.RS, state != SupportState.LS)


def sole_centre(sole_pose, foot: str, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """Centre (x, y) in W (m) of a foot's sole polygon.

    Args:
        sole_pose: (4,) [x, y, z, yaw] of the sole frame in W (m, rad).
        foot: "left" or "right".
        robot: whose sole polygon.
    """
    x, y, _, yaw = np.asarray(sole_pose, dtype=float).tolist()
    cx = 0.5 * (robot.sole_x[0] + robot.sole_x[1])
    cy = 0.5 * (robot.sole_y[foot][0] + robot.sole_y[foot][1])
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([x + c * cx - s * cy, y + s * cx + c * cy])


def point_in_sole(p_xy, sole_pose, foot: str, margin: float, robot: RobotDescription = HUMANOID) -> bool:
    """True if a point (x, y in W, m) lies inside ``robot``'s ``foot`` sole polygon shrunk
    by margin (m).

    False for a NaN point.
    """
    x, y, _, yaw = np.asarray(sole_pose, dtype=float)
    dx, dy = float(p_xy[0]) - x, float(p_xy[1]) - y
    c, s = math.cos(yaw), math.sin(yaw)
    px, py = c * dx + s * dy, -s * dx + c * dy
    y_low, y_high = robot.sole_y[foot]
    return bool(robot.sole_x[0] + margin <= px <= robot.sole_x[1] - margin
                and y_low + margin <= py <= y_high - margin)


def sole_gap(free_pose, free_foot: str, support_pose, support_foot: str,
             robot: RobotDescription = HUMANOID) -> tuple[float, np.ndarray]:
    """Horizontal gap (m) between two of ``robot``'s sole polygons, and the unit direction
    (2,) in W in which moving the free sole widens it.

    The gap is the polygons' distance; if they overlap it is minus the centres'
    distance (an overlap is always "too close"), and the direction is then from the
    support sole's centre to the free sole's. Plain floats: it runs every tick the
    free foot is driven sideways.
    """
    free = sole_polygon_in_world(free_foot, np.asarray(free_pose[:2], float), float(free_pose[3]), robot).tolist()
    support = sole_polygon_in_world(support_foot, np.asarray(support_pose[:2], float),
                                    float(support_pose[3]), robot).tolist()
    best, bx, by = math.inf, 0.0, 0.0
    for points, polygon, sign in ((free, support, 1.0), (support, free, -1.0)):
        for px, py in points:
            for i in range(4):
                ax, ay = polygon[i]
                ex, ey = polygon[(i + 1) % 4][0] - ax, polygon[(i + 1) % 4][1] - ay
                t = min(1.0, max(0.0, ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)))
                dx, dy = px - (ax + t * ex), py - (ay + t * ey)
                d = math.hypot(dx, dy)
                if d < best:
                    best, bx, by = d, sign * dx, sign * dy
    if best < 1e-12 or _overlap(free, support):
        cx = sum(p[0] for p in free) / 4 - sum(p[0] for p in support) / 4
        cy = sum(p[1] for p in free) / 4 - sum(p[1] for p in support) / 4
        norm = math.hypot(cx, cy)
        return -norm, (np.array([cx, cy]) / norm if norm > 1e-12 else np.array([0.0, 1.0]))
    return best, np.array([bx, by]) / best


def _overlap(a, b) -> bool:
    """Separating-axis test of two convex quadrilaterals (counter-clockwise corners)."""
    for polygon in (a, b):
        for i in range(4):
            nx = -(polygon[(i + 1) % 4][1] - polygon[i][1])
            ny = polygon[(i + 1) % 4][0] - polygon[i][0]
            pa = [x * nx + y * ny for x, y in a]
            pb = [x * nx + y * ny for x, y in b]
            if max(pa) < min(pb) or max(pb) < min(pa):
                return False
    return True


def _move_toward(value: float, target: float, max_step: float) -> float:
    """Moves value toward target by at most max_step."""
    return value + clamp(target - value, -max_step, max_step)


def _initial_s(state, r_xy, c_l, segment, length) -> float:
    """Segment parameter of the initial r_ref (projection, support end in xS)."""
    if state in (SupportState.LS, SupportState.RS):
        return _SIDE_OF[state].end
    if length <= _MIN_SEGMENT_LENGTH:
        return 0.5
    return clamp(np.dot(r_xy - c_l, segment) / length**2, 0.0, 1.0)


def step_machine(params: SupervisorParams, machine: MachineState,
                 inputs: SupervisorInputs, dt: float, *,
                 max_linear_speed: float, robot: RobotDescription = HUMANOID) -> tuple[MachineState, SupervisorOutputs]:
    """Advances the machine one tick of dt seconds; ``max_linear_speed`` (m/s) is a full
    lever's linear speed (the input device's), which normalises a foot's z command;
    ``robot``: whose sole polygons.

    Returns the new state and this tick's outputs; ``machine`` is not modified.
    """
    twists = np.asarray(inputs.twists, dtype=float).reshape(NUM_TWISTS)
    if inputs.capture_step and machine.initialised:
        gated = twists.copy()
        for foot in ("left", "right"):
            gated[_FOOT_SLICE[foot]] = 0.0
        left_support, right_support = support_feet(machine.state)
        reason = SupervisorReason.CAPTURE_STEP
        carrying = {"right": SupportState.LS, "left": SupportState.RS}.get(inputs.capture_swing, machine.state)
        return machine, SupervisorOutputs(state=carrying, r_ref=np.array(machine.r_ref, float),
                                          gated_twists=gated, left_is_support=left_support,
                                          right_is_support=right_support, reason=reason,
                                          detail=REASON_TEXT[reason])
    c_l = sole_centre(inputs.left_sole, "left", robot)
    c_r = sole_centre(inputs.right_sole, "right", robot)
    segment = c_r - c_l
    length = math.sqrt(segment.dot(segment))  # np.linalg.norm's own formula, without its overhead
    s = (machine.s if machine.initialised
         else _initial_s(machine.state, np.asarray(machine.r_ref[:2], float), c_l, segment, length))
    # Segment-parameter change per tick at com_shift_speed.
    full_step = (params.com_shift_speed * dt / length
                 if length > _MIN_SEGMENT_LENGTH else 0.0)

    deadband = params.command_deadband
    foot = {name: twists[_FOOT_SLICE[name]].tolist() for name in ("left", "right")}
    z_cmd = {name: (v[VZ] if abs(v[VZ]) > deadband else 0.0) for name, v in foot.items()}
    moves = {name: any(abs(c) > deadband for c in v[:VZ]) for name, v in foot.items()}
    commanded = {name: moves[name] or z_cmd[name] != 0.0 for name in foot}
    fz = {"left": float(inputs.fz_l), "right": float(inputs.fz_r)}
    sole = {"left": inputs.left_sole, "right": inputs.right_sole}
    # Transition 9: signed speed of r_ref toward the right sole centre, as a
    # fraction of com_shift_speed.
    shift = clamp((z_cmd["left"] - z_cmd["right"]) / max_linear_speed, -1.0, 1.0)

    state = machine.state
    reason = SupervisorReason.NONE
    detail = ""

    if inputs.return_to_cs and state in (SupportState.CS, SupportState.LBS, SupportState.RBS):
        # Transition 10; foot commands wait until the request ends.
        state = SupportState.CS
        s = _move_toward(s, 0.5, full_step)
        if commanded["left"] or commanded["right"]:
            reason = SupervisorReason.FOOT_COMMANDS_IGNORED_RETURNING_TO_CS
    elif state == SupportState.CS:
        if shift < 0.0:  # Transition 1
            state = SupportState.LBS
        elif shift > 0.0:  # Transition 2
            state = SupportState.RBS
        if shift != 0.0:
            s = clamp(s + shift * full_step, 0.0, 1.0)
            side = _SIDE_OF[state]
            if z_cmd[side.other] > 0.0:  # a lift starts by waiting in xBS
                reason, detail = _lift_condition(params, side, s, length, inputs.zmp,
                                                 sole[side.support], fz[side.other], robot)
        else:
            s = _move_toward(s, 0.5, full_step)
            if z_cmd["left"] != 0.0 or z_cmd["right"] != 0.0:
                reason = SupervisorReason.FOOT_Z_COMMANDS_CANCEL
        if reason == SupervisorReason.NONE:
            reason = _both_support_refusal(moves)
    elif state in (SupportState.LBS, SupportState.RBS):
        side = _SIDE_OF[state]
        s = clamp(s + shift * full_step, 0.0, 1.0)  # Transition 9
        if z_cmd[side.other] > 0.0:
            reason, detail = _lift_condition(params, side, s, length, inputs.zmp,
                                             sole[side.support], fz[side.other], robot)
            if reason == SupervisorReason.NONE:  # Transitions 3, 6
                state = side.single
        elif z_cmd[side.support] > 0.0:
            reason = (SupervisorReason.LEFT_LIFT_REFUSED_LEFT_IS_SUPPORT if side.support == "left"
                      else SupervisorReason.RIGHT_LIFT_REFUSED_RIGHT_IS_SUPPORT)
        if reason == SupervisorReason.NONE:
            reason = _both_support_refusal(moves)
    else:  # LS, RS: Transitions 4, 7 (free foot passes), 5, 8 (touchdown)
        side = _SIDE_OF[state]
        s = _move_toward(s, side.end, full_step)
        if z_cmd[side.other] < 0.0 and fz[side.other] >= params.force_threshold:
            state = side.boundary
        if inputs.return_to_cs:
            reason = (SupervisorReason.RETURN_TO_CS_REFUSED_RIGHT_FREE if side.other == "right"
                      else SupervisorReason.RETURN_TO_CS_REFUSED_LEFT_FREE)
        elif commanded[side.support]:
            reason = (SupervisorReason.LEFT_SUPPORT_FOOT_COMMAND_REFUSED
                      if side.support == "left"
                      else SupervisorReason.RIGHT_SUPPORT_FOOT_COMMAND_REFUSED)

    if inputs.com_shift_held and machine.initialised and machine.state in (
            SupportState.CS, SupportState.LBS, SupportState.RBS):
        s = machine.s
        if reason in (SupervisorReason.NONE, SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_LEFT_CENTRE,
                      SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_RIGHT_CENTRE):
            reason, detail = SupervisorReason.COM_SHIFT_HELD_JOINT_LIMIT, ""
    left_support, right_support = support_feet(state)
    gated = twists.copy()
    if left_support:
        gated[_FOOT_SLICE["left"]] = 0.0
    if right_support:
        gated[_FOOT_SLICE["right"]] = 0.0
    if state in (SupportState.LS, SupportState.RS):
        side = _SIDE_OF[state]
        free = gated[_FOOT_SLICE[side.other]]
        if abs(free[3]) > deadband or abs(free[4]) > deadband:
            gap, away = sole_gap(sole[side.other], side.other, sole[side.support], side.support, robot)
            approach = float(free[3:5] @ away)
        else:
            gap, approach = math.inf, 0.0
        if params.foot_clearance > 0 and gap < params.foot_clearance and approach < -deadband:
            free[3:5] -= approach * away
            if reason == SupervisorReason.NONE:
                reason = SupervisorReason.FREE_FOOT_CLEARANCE
                detail = (f"{REASON_TEXT[reason]} (gap {1e3 * gap:.1f} mm < "
                          f"{1e3 * params.foot_clearance:.0f} mm)")
        height = float(sole[side.other][2]) - float(sole[side.support][2])
        if height < params.landing_height and free[VZ] < -params.landing_speed:
            free[VZ] = -params.landing_speed
            if reason == SupervisorReason.NONE:
                reason = SupervisorReason.FREE_FOOT_LANDING
                detail = f"{REASON_TEXT[reason]} ({1e3 * params.landing_speed:.3g} mm/s below {1e3 * height:.1f} mm)"
    r_ref = np.array([*(c_l + s * segment), machine.r_ref[2]])
    new_machine = MachineState(state=state, s=s, r_ref=r_ref, initialised=True)
    outputs = SupervisorOutputs(state=state, r_ref=r_ref.copy(), gated_twists=gated,
                                left_is_support=left_support, right_is_support=right_support,
                                reason=reason, detail=detail or REASON_TEXT[reason])
    return new_machine, outputs


def _both_support_refusal(moves) -> SupervisorReason:
    """Reason for refused x/y/rotation foot commands while both feet support."""
    if moves["left"]:
        return SupervisorReason.LEFT_FOOT_MOTION_REFUSED_BOTH_SUPPORT
    if moves["right"]:
        return SupervisorReason.RIGHT_FOOT_MOTION_REFUSED_BOTH_SUPPORT
    return SupervisorReason.NONE


def _lift_condition(params, side, s, length, zmp, support_sole, fz_other, robot: RobotDescription):
    """Checks Transitions 3 / 6 for a continuing lift of side.other.

    Returns (reason, detail): NONE if the lift may start, else the first
    unmet condition in the order r_ref at centre, ZMP inside, foot unloaded.
    """
    distance = abs(s - side.end) * length
    if not distance <= params.centre_tolerance:
        reason = (SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_LEFT_CENTRE if side.support == "left"
                  else SupervisorReason.LIFT_WAITS_R_REF_NOT_AT_RIGHT_CENTRE)
        return reason, (f"{REASON_TEXT[reason]} ({1e3 * distance:.1f} mm > "
                        f"{1e3 * params.centre_tolerance:.1f} mm)")
    if not point_in_sole(zmp, support_sole, side.support, params.zmp_margin, robot):
        reason = (SupervisorReason.LIFT_WAITS_ZMP_OUTSIDE_LEFT_SOLE if side.support == "left"
                  else SupervisorReason.LIFT_WAITS_ZMP_OUTSIDE_RIGHT_SOLE)
        return reason, (f"{REASON_TEXT[reason]} (ZMP=({zmp[0]:.3f}, {zmp[1]:.3f}) m, "
                        f"margin {1e3 * params.zmp_margin:.0f} mm)")
    if not fz_other < params.force_threshold:
        reason = (SupervisorReason.LIFT_WAITS_RIGHT_FOOT_LOADED if side.other == "right"
                  else SupervisorReason.LIFT_WAITS_LEFT_FOOT_LOADED)
        tag = "fz_r" if side.other == "right" else "fz_l"
        return reason, (f"{REASON_TEXT[reason]} "
                        f"({tag}={fz_other:.4g} N >= {params.force_threshold:.4g} N)")
    return SupervisorReason.NONE, ""


class FootStateMachine:
    """Stateful wrapper of ``step_machine``.

    Args:
        params: thresholds and speeds.
        r_ref_initial: (3,) initial CoM reference (m) in W; its z is held for
            good, its xy is projected onto the sole-centre segment at the first
            tick (in LS / RS r_ref starts at the support sole centre).
        initial_state: initial support state (None: ``params.initial_state``).
        max_linear_speed: m/s of a full lever (the input device's).
        robot: whose sole polygons.
    """

    def __init__(self, params: SupervisorParams, r_ref_initial,
                 initial_state: SupportState | None = None, *, max_linear_speed: float = 0.05,
                 robot: RobotDescription = HUMANOID):
        r_ref_initial = np.asarray(r_ref_initial, dtype=float).reshape(3)
        self.params = params
        self.robot = robot
        self.max_linear_speed = float(max_linear_speed)
        if initial_state is None:
            initial_state = SupportState[params.initial_state]
        self.machine = MachineState(state=SupportState(initial_state), s=math.nan,
                                    r_ref=r_ref_initial.copy(), initialised=False)

    @property
    def state(self) -> SupportState:
        """Current support state."""
        return self.machine.state

    @property
    def r_ref(self) -> np.ndarray:
        """Current CoM reference (m) in W."""
        return self.machine.r_ref.copy()

    @property
    def s(self) -> float:
        """Segment parameter (0 at the left sole centre, 1 at the right; NaN before a tick)."""
        return self.machine.s

    def step(self, inputs: SupervisorInputs, dt: float = 0.005) -> SupervisorOutputs:
        """Advances one tick of dt seconds and returns its outputs."""
        self.machine, outputs = step_machine(self.params, self.machine, inputs, dt,
                                             max_linear_speed=self.max_linear_speed, robot=self.robot)
        return outputs
