"""Command governor: every operator twist limited to what the robot can do, plain numpy.

The supervisor (``systems/supervision/foot_state_supervisor.py``) runs it every tick on the twists
that its state machine let through, so that the live keyboard, the gamepad, LCM and a
scripted timeline all pass the same limits. It is beyond the paper (whose operator was
trusted) and switched off by ``GovernorLimits.enabled = False``.

Every limit is a *virtual wall*: a twist component that moves a quantity ``x`` toward
its bound ``b`` is scaled by ``clamp(d / band, 0, 1)``, ``d`` the distance left to the
bound, so the speed falls in proportion to the distance and reaches zero at the wall
(the quantity approaches it exponentially and never crosses it); the component that
moves away from the wall always passes. The walls, each with its reason:

* **Torso attitude.** The waist's roll, pitch and yaw (yaw about the soles' mean yaw),
  from the reference model, within ``torso_roll``, ``torso_pitch``, ``torso_yaw`` (rad);
  the wall acts on the roll-pitch-yaw rates of the torso's angular command.
* **Head attitude.** The head's roll, pitch, yaw relative to the waist within
  ``head_roll``, ``head_pitch``, ``head_yaw`` (rad).
* **Hands.** Each hand's position in the waist frame stays within ``hand_reach`` (m) of
  its shoulder and ``hand_body_clearance`` (m) outside the body box (torso and legs,
  the robot description's ``body_box`` in the waist frame): the linear command's component toward the wall is
  limited to ``max_linear_speed * clamp(d / position_band, 0, 1)``.
* **Free foot.** In LS / RS, relative to the support sole (its frame, y mirrored so that
  +y points away from the support foot): x within ``foot_x`` (m), y within ``foot_y``
  (m), height within ``foot_max_height`` (m), yaw and tilt within ``foot_yaw`` and
  ``foot_tilt`` (rad). Every sole corner stays ``foot_corner_clearance`` (m) above the
  support sole's plane unless the sole is level (tilt below ``foot_level_tilt``), when
  it may come down flat to land (the supervisor's landing speed applies); a down command
  turns the sole level so that it can (its roll and pitch rates become
  ``-landing_level_rate`` (1/s) times the tilt, at most ``landing_level_speed`` (rad/s),
  in place of the operator's). A free foot
  that carries ``contact_force`` (N) or more without a down command has met something:
  it is held (only a lift passes) and is not a touchdown.
* **Balance of the whole.** Head, hands and torso commands are scaled by a factor that
  falls from 1 to 0 as the measured ZMP's depth inside the support polygon goes from
  ``zmp_margin + zmp_slow_band`` to ``zmp_margin`` (the supervisor's margin). The factor
  falls within ``slow_fall_time`` and rises back within ``slow_rise_time`` (s), so the
  motion slows smoothly instead of stopping in one tick. During a capture step the
  upper body is held (the stabilizer owns the balance then).

Joint position and velocity limits are enforced inside the RMC solve (a twist scale per
target, ``systems/motion/rmc.py``); the governor reports them with the others.

Twists are ``[wx, wy, wz, vx, vy, vz]`` (rad/s, m/s) in W, stacked in
``systems.operator.joystick.TARGETS`` order. Poses are Drake ``RigidTransform`` in W.
"""

import dataclasses
import enum
import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from models.robot_description import HUMANOID
from systems.operator.joystick import TARGETS, TWIST_SIZE, twist_slice
from systems.scalar import any_nonzero, clamp
from systems.zmp import depth_inside, hull_of_points

SLICE = {name: twist_slice(name) for name in TARGETS}
UPPER_BODY = ("head", "right_hand", "left_hand", "torso")
REPORT_TOLERANCE = 1e-4   # rad/s or m/s: a smaller change of a twist is not reported

#: The body box (m) in the waist frame that a hand must keep out of: the torso, the
#: chest and the legs of the project's humanoid, [x_min, x_max], [y_min, y_max], [z_min, z_max].
BODY_BOX = HUMANOID.body_box


class GovernorLimit(enum.IntEnum):
    """Which wall held a command on a tick (NONE: none did)."""

    NONE = 0
    TORSO_ATTITUDE = 1
    HEAD_ATTITUDE = 2
    HAND_REACH = 3
    HAND_BODY = 4
    FOOT_WORKSPACE = 5
    FOOT_TILT = 6
    FOOT_CORNER_CLEARANCE = 7
    FOOT_UNEXPECTED_CONTACT = 8
    ZMP_NEAR_EDGE = 9
    FOOT_LEVELLING = 10


@dataclasses.dataclass
class GovernorLimits:
    """The walls (units in each line). ``enabled = False`` passes every command unchanged."""

    enabled: bool = True
    torso_roll: list[float] = dataclasses.field(default_factory=lambda: [-0.15, 0.15])   # rad
    torso_pitch: list[float] = dataclasses.field(default_factory=lambda: [-0.15, 0.30])  # rad, + leans forward
    torso_yaw: list[float] = dataclasses.field(default_factory=lambda: [-0.50, 0.50])    # rad, about the soles' mean yaw
    head_roll: list[float] = dataclasses.field(default_factory=lambda: [-0.30, 0.30])    # rad, relative to the waist
    head_pitch: list[float] = dataclasses.field(default_factory=lambda: [-0.35, 0.70])   # rad
    head_yaw: list[float] = dataclasses.field(default_factory=lambda: [-0.70, 0.70])     # rad
    attitude_band: float = 0.10          # rad, an attitude wall's slow-down band
    hand_reach: float = 0.62             # m, hand frame from its shoulder
    hand_body_clearance: float = 0.03    # m, hand frame outside the body box
    position_band: float = 0.03          # m, a position wall's slow-down band
    foot_x: list[float] = dataclasses.field(default_factory=lambda: [-0.25, 0.30])   # m, free sole origin in the support sole frame
    foot_y: list[float] = dataclasses.field(default_factory=lambda: [0.12, 0.40])    # m, away from the support foot
    foot_max_height: float = 0.15        # m, above the support sole
    foot_yaw: list[float] = dataclasses.field(default_factory=lambda: [-0.50, 0.50])  # rad, relative to the support sole
    foot_tilt: float = 0.30              # rad, |roll| and |pitch| relative to the support sole
    foot_level_tilt: float = 0.02        # rad, below which the sole counts as level (it may land)
    foot_corner_clearance: float = 0.01  # m, every corner above the support sole's plane unless level
    landing_level_rate: float = 1.0      # 1/s, a down command turns a tilted sole level at this rate (0: off)
    landing_level_speed: float = 0.2     # rad/s, and at most this fast
    contact_force: float = 25.0          # N, a free foot carrying this much has met something
    zmp_slow_band: float = 0.02          # m, beyond zmp_margin, over which the upper body slows
    slow_fall_time: float = 0.05         # s, the balance factor's fastest fall from 1 to 0
    slow_rise_time: float = 0.25         # s, and its fastest rise

    def validate(self, prefix: str = "governor") -> None:
        """Raises ValueError naming the field and what is allowed."""
        for name in ("torso_roll", "torso_pitch", "torso_yaw", "head_roll", "head_pitch", "head_yaw",
                     "foot_x", "foot_y", "foot_yaw"):
            lo_hi = getattr(self, name)
            if not (len(lo_hi) == 2 and all(math.isfinite(v) for v in lo_hi) and lo_hi[0] < lo_hi[1]):
                raise ValueError(f"{prefix}.{name}: {lo_hi!r} is not allowed; must be [lower, upper] "
                                 "with lower < upper")
        for name in ("torso_roll", "torso_pitch", "head_roll"):
            lo, hi = getattr(self, name)
            if not (lo <= 0.0 <= hi and max(-lo, hi) < math.radians(30.0)):
                raise ValueError(f"{prefix}.{name}: {[lo, hi]!r} is not allowed; must contain 0 and stay "
                                 "within +-30 deg (0.52 rad), the fall criterion")
        positive = ("attitude_band", "position_band", "hand_reach", "foot_max_height", "foot_tilt",
                    "contact_force", "zmp_slow_band", "slow_fall_time", "slow_rise_time")
        non_negative = ("hand_body_clearance", "foot_level_tilt", "foot_corner_clearance",
                        "landing_level_rate", "landing_level_speed")
        for name in positive + non_negative:
            value = float(getattr(self, name))
            ok = value > 0 if name in positive else value >= 0
            if not (ok and math.isfinite(value)):
                raise ValueError(f"{prefix}.{name}: {value!r} is not allowed; must be "
                                 f"{'positive' if name in positive else 'non-negative'}")
        if self.foot_level_tilt >= self.foot_tilt:
            raise ValueError(f"{prefix}.foot_level_tilt: {self.foot_level_tilt!r} is not allowed; "
                             f"must be below foot_tilt ({self.foot_tilt})")


@dataclasses.dataclass
class GovernorInputs:
    """One tick's view of the robot.

    Attributes:
        X_WB, X_WHead: the reference model's waist and head poses.
        X_WHand: {"right", "left"}: the reference hand frames.
        X_WSole: {"left", "right"}: the reference sole frames.
        free_foot: "left" / "right" in LS / RS, None when both feet support.
        support_feet: the feet that carry the robot ("left", "right" or both).
        measured_soles: {"left", "right"}: measured [x, y, z, yaw] (m, rad) of the soles.
        fz: {"left", "right"}: measured normal forces (N).
        zmp: (2,) measured ZMP (m, W); NaN when no foot is loaded.
        capture_step: True while the stabilizer's capture step moves the feet.
        max_linear_speed: m/s of a full lever (the walls' full speed).
        zmp_margin: m, the supervisor's margin.
    """

    X_WB: RigidTransform
    X_WHead: RigidTransform
    X_WHand: dict
    X_WSole: dict
    free_foot: str | None
    support_feet: tuple
    measured_soles: dict
    fz: dict
    zmp: np.ndarray
    capture_step: bool
    max_linear_speed: float
    zmp_margin: float


@dataclasses.dataclass
class GovernorResult:
    """The governed twists (36,), the balance factor after this tick and the limits that held."""

    twists: np.ndarray
    balance_factor: float
    limits: list            # (GovernorLimit, target, detail) of every wall that held, first the strongest
    held_foot: str | None   # a free foot held after an unexpected contact


def wall_scale(value: float, lower: float, upper: float, rate: float, band: float) -> float:
    """The factor in [0, 1] for a rate that moves ``value`` toward the bound it heads for.

    ``clamp(d / band, 0, 1)`` with ``d`` the distance from ``value`` to ``upper`` (rate > 0)
    or to ``lower`` (rate < 0); 1 for a zero rate.
    """
    if rate > 0.0:
        return clamp((upper - value) / band, 0.0, 1.0)
    if rate < 0.0:
        return clamp((value - lower) / band, 0.0, 1.0)
    return 1.0


def attitude_wall(rpy: np.ndarray, omega_parent: np.ndarray, bounds, band: float):
    """Limits an angular velocity (in the parent frame of ``rpy``) by per-angle walls.

    Args:
        rpy: (3,) roll, pitch, yaw (rad) of the body in the parent frame (yaw already offset).
        omega_parent: (3,) the commanded angular velocity (rad/s), parent frame.
        bounds: three (lower, upper) pairs (rad) for roll, pitch, yaw.
        band: rad.

    Returns: (omega (3,), the smallest factor applied, the index of its angle or -1).
    """
    if not np.any(omega_parent):
        return omega_parent, 1.0, -1
    rpy_obj = RollPitchYaw(rpy)
    if abs(math.cos(rpy[1])) < 1e-3:   # gimbal lock: no rpy rates; hold
        return np.zeros(3), 0.0, 1
    rates = rpy_obj.CalcRpyDtFromAngularVelocityInParent(omega_parent)
    worst, index = 1.0, -1
    for i in range(3):
        f = wall_scale(float(rpy[i]), bounds[i][0], bounds[i][1], float(rates[i]), band)
        if f < worst:
            worst, index = f, i
        rates[i] *= f
    if index < 0:
        return omega_parent, 1.0, -1
    return rpy_obj.CalcAngularVelocityInParentFromRpyDt(rates), worst, index


def position_wall(v: np.ndarray, distance: float, normal: np.ndarray, speed: float, band: float):
    """Limits the velocity ``v``'s component against ``normal`` (the direction in which
    ``distance`` grows) to ``speed * clamp(distance / band, 0, 1)``. Returns (v, held)."""
    allowed = -speed * clamp(distance / band, 0.0, 1.0)
    approach = float(v @ normal)
    if approach >= allowed:
        return v, False
    return v + (allowed - approach) * normal, True


def box_distance(p: np.ndarray, box) -> tuple[float, np.ndarray]:
    """Signed distance (m) of ``p`` from an axis-aligned box (negative inside) and the unit
    direction in which it grows."""
    outside = np.array([max(lo - x, 0.0, x - hi) for x, (lo, hi) in zip(p, box)])
    if outside.any():
        d = float(np.linalg.norm(outside))
        sign = np.array([1.0 if x > hi else -1.0 if x < lo else 0.0 for x, (lo, hi) in zip(p, box)])
        return d, sign * outside / d
    gaps = [(x - lo, -1.0, i) for i, (x, (lo, hi)) in enumerate(zip(p, box))] + \
           [(hi - x, 1.0, i) for i, (x, (lo, hi)) in enumerate(zip(p, box))]
    gap, sign, i = min(gaps)
    n = np.zeros(3)
    n[i] = sign
    return -gap, n


def support_polygon(inputs: GovernorInputs, sole_corners: dict) -> list:
    """Corners [(x, y), ...] (m, W, counter-clockwise) of the measured support polygon: the
    support sole, or both soles' convex hull. Plain floats: it runs every tick."""
    points = []
    for side in inputs.support_feet:
        x, y, _, yaw = np.asarray(inputs.measured_soles[side], dtype=float).tolist()
        c, s = math.cos(yaw), math.sin(yaw)
        points += [(x + c * px - s * py, y + s * px + c * py) for px, py in sole_corners[side]]
    return points if len(inputs.support_feet) == 1 else hull_of_points(points)


class CommandGovernor:
    """The walls of the module docstring, stateful only in the balance factor.

    Args:
        limits: the walls.
        shoulders_B: {"right", "left"}: each shoulder's position (3,) in the waist frame (m).
        sole_corners: {"left", "right"}: each sole's corners (4, 2) in its sole frame (m).
        dt: the tick (s).
        body_box: the box a hand keeps out of, [x_min, x_max], [y_min, y_max], [z_min,
            z_max] (m) in the waist frame (the robot description's ``body_box``).
    """

    def __init__(self, limits: GovernorLimits, shoulders_B: dict, sole_corners: dict, dt: float = 0.005, *,
                 body_box=BODY_BOX):
        limits.validate()
        if body_box is None:
            raise ValueError("body_box: the governor's hand wall needs the body box (the robot "
                             "description's body_box)")
        self.limits = limits
        self._body_box = tuple(tuple(float(v) for v in lo_hi) for lo_hi in body_box)
        self._shoulders_B = {k: np.asarray(v, float).reshape(3) for k, v in shoulders_B.items()}
        self._corners = {k: np.column_stack([np.asarray(v, float), np.zeros(len(v))])
                         for k, v in sole_corners.items()}
        self._corners_2d = {k: [(float(x), float(y)) for x, y in v] for k, v in sole_corners.items()}
        self._dt = float(dt)

    def apply(self, twists: np.ndarray, inputs: GovernorInputs, balance_factor: float) -> GovernorResult:
        """Governs one tick's twists (36,); ``balance_factor`` is the last tick's (1 at start)."""
        twists = np.asarray(twists, dtype=float).reshape(TWIST_SIZE)
        out = twists.copy()
        if not self.limits.enabled:
            return GovernorResult(out, 1.0, [], None)
        held = []
        factor = self._balance_factor(inputs, balance_factor)
        if factor < 1.0 - 1e-9:
            for name in UPPER_BODY:
                if any_nonzero(out[SLICE[name]]):
                    out[SLICE[name]] *= factor
                    held.append((GovernorLimit.ZMP_NEAR_EDGE, name, f"x{factor:.2f}"))
        self._torso(out, inputs, held)
        self._head(out, inputs, held)
        for side in ("right", "left"):
            self._hand(out, inputs, side, held)
        held_foot = None
        if inputs.free_foot is not None:
            held_foot = self._free_foot(out, inputs, inputs.free_foot, held)
        # a wall that changed its target's twist by no more than REPORT_TOLERANCE held nothing
        # the operator could notice (the input filter's tail, rounding)
        changed = {name: float(np.abs(out[SLICE[name]] - twists[SLICE[name]]).max()) > REPORT_TOLERANCE
                   for name in {h[1] for h in held}}
        held = [h for h in held if changed[h[1]] or h[0] == GovernorLimit.FOOT_UNEXPECTED_CONTACT]
        return GovernorResult(out, factor, held, held_foot)

    # -- balance ----------------------------------------------------------------

    def _balance_factor(self, inputs: GovernorInputs, previous: float) -> float:
        lim = self.limits
        if inputs.capture_step:
            target = 0.0
        else:
            zmp = inputs.zmp
            if not (math.isfinite(zmp[0]) and math.isfinite(zmp[1])):
                target = 0.0
            else:
                depth = depth_inside(zmp, support_polygon(inputs, self._corners_2d))
                target = clamp((depth - inputs.zmp_margin) / lim.zmp_slow_band, 0.0, 1.0)
        fall, rise = self._dt / lim.slow_fall_time, self._dt / lim.slow_rise_time
        return clamp(target, previous - fall, previous + rise)

    # -- upper body ----------------------------------------------------------------

    def _torso(self, out, inputs: GovernorInputs, held) -> None:
        w = out[SLICE["torso"]][:3]
        if not any_nonzero(w):
            return
        lim = self.limits
        rpy = RollPitchYaw(inputs.X_WB.rotation()).vector()
        yaw_l = RollPitchYaw(inputs.X_WSole["left"].rotation()).yaw_angle()
        yaw_r = RollPitchYaw(inputs.X_WSole["right"].rotation()).yaw_angle()
        mean_yaw = math.atan2(math.sin(yaw_l) + math.sin(yaw_r), math.cos(yaw_l) + math.cos(yaw_r))
        rpy_rel = rpy.copy()
        rpy_rel[2] = math.remainder(rpy[2] - mean_yaw, 2 * math.pi)
        w_new, f, i = attitude_wall(rpy_rel, w, (lim.torso_roll, lim.torso_pitch, lim.torso_yaw),
                                    lim.attitude_band)
        if i >= 0:
            out[SLICE["torso"].start:SLICE["torso"].start + 3] = w_new
            held.append((GovernorLimit.TORSO_ATTITUDE, "torso", f"{'roll pitch yaw'.split()[i]} x{f:.2f}"))

    def _head(self, out, inputs: GovernorInputs, held) -> None:
        w = out[SLICE["head"]][:3]
        if not any_nonzero(w):
            return
        lim = self.limits
        R_WB = inputs.X_WB.rotation()
        R_BH = R_WB.inverse() @ inputs.X_WHead.rotation()
        w_B = R_WB.inverse() @ w
        w_new, f, i = attitude_wall(RollPitchYaw(R_BH).vector(), w_B,
                                    (lim.head_roll, lim.head_pitch, lim.head_yaw), lim.attitude_band)
        if i >= 0:
            out[SLICE["head"].start:SLICE["head"].start + 3] = R_WB @ w_new
            held.append((GovernorLimit.HEAD_ATTITUDE, "head", f"{'roll pitch yaw'.split()[i]} x{f:.2f}"))

    def _hand(self, out, inputs: GovernorInputs, side: str, held) -> None:
        name = f"{side}_hand"
        s = SLICE[name]
        v_W = out[s][3:]
        if not any_nonzero(v_W):
            return
        lim = self.limits
        R_WB = inputs.X_WB.rotation()
        p_BH = inputs.X_WB.inverse() @ inputs.X_WHand[side].translation()
        v = R_WB.inverse() @ v_W
        speed = inputs.max_linear_speed
        # reach: distance = reach - |p - shoulder|, growing toward the shoulder
        r = p_BH - self._shoulders_B[side]
        norm = float(np.linalg.norm(r))
        if norm > 1e-9:
            v, hit = position_wall(v, lim.hand_reach - norm, -r / norm, speed, lim.position_band)
            if hit:
                held.append((GovernorLimit.HAND_REACH, name, f"{1e3 * norm:.0f} mm from the shoulder"))
        d, n = box_distance(p_BH, self._body_box)
        v, hit = position_wall(v, d - lim.hand_body_clearance, n, speed, lim.position_band)
        if hit:
            held.append((GovernorLimit.HAND_BODY, name, f"{1e3 * d:.0f} mm from the body"))
        out[s.start + 3:s.stop] = R_WB @ v

    # -- the free foot ----------------------------------------------------------------

    def _free_foot(self, out, inputs: GovernorInputs, free: str, held) -> str | None:
        support = "left" if free == "right" else "right"
        lim = self.limits
        s = SLICE[f"{free}_foot"]
        twist = out[s]
        fz = float(inputs.fz[free])
        commanded_down = twist[5] < 0.0
        if fz >= lim.contact_force and not commanded_down:
            twist[:5] = 0.0
            twist[5] = max(twist[5], 0.0)
            held.append((GovernorLimit.FOOT_UNEXPECTED_CONTACT, f"{free}_foot",
                         f"{fz:.0f} N without a down command"))
            return free
        if not any_nonzero(twist):
            return None
        X_WS = inputs.X_WSole[support]
        X_WF = inputs.X_WSole[free]
        R_WS = X_WS.rotation()
        R_SW = R_WS.inverse()
        mirror = 1.0 if free == "left" else -1.0      # +y away from the support foot
        p_SF = X_WS.inverse() @ X_WF.translation()
        w_S = R_SW @ twist[:3]
        v_S = R_SW @ twist[3:]
        # workspace of the sole origin and its height
        speed, band = inputs.max_linear_speed, lim.position_band
        walls = ((0, p_SF[0], lim.foot_x, 1.0), (1, mirror * p_SF[1], lim.foot_y, mirror),
                 (2, p_SF[2], (-math.inf, lim.foot_max_height), 1.0))
        for axis, value, (lo, hi), sign in walls:
            rate = sign * v_S[axis]
            f = wall_scale(value, lo, hi, rate, band)
            if f < 1.0:
                v_S[axis] *= f
                held.append((GovernorLimit.FOOT_WORKSPACE, f"{free}_foot", f"{'xyz'[axis]} x{f:.2f}"))
        # tilt and yaw relative to the support sole
        R_SF = R_SW @ X_WF.rotation()
        rpy = RollPitchYaw(R_SF).vector()
        rpy_mirror = np.array([mirror * rpy[0], rpy[1], mirror * rpy[2]])
        w_m = np.array([mirror * w_S[0], w_S[1], mirror * w_S[2]])
        tilt = (-lim.foot_tilt, lim.foot_tilt)
        yaw = tuple(lim.foot_yaw)
        w_m, f, i = attitude_wall(rpy_mirror, w_m, (tilt, tilt, yaw), lim.attitude_band)
        if i >= 0:
            w_S = np.array([mirror * w_m[0], w_m[1], mirror * w_m[2]])
            held.append((GovernorLimit.FOOT_TILT, f"{free}_foot", f"{'roll pitch yaw'.split()[i]} x{f:.2f}"))
        level = max(abs(rpy[0]), abs(rpy[1])) < lim.foot_level_tilt
        if v_S[2] < 0.0 and lim.landing_level_rate > 0.0:
            # a down command levels a tilted sole (roll and pitch toward the support sole's)
            rates = RollPitchYaw(rpy).CalcRpyDtFromAngularVelocityInParent(w_S)
            for k in (0, 1):
                rates[k] = clamp(-lim.landing_level_rate * rpy[k], -lim.landing_level_speed,
                                 lim.landing_level_speed)
            w_S = RollPitchYaw(rpy).CalcAngularVelocityInParentFromRpyDt(rates)
            held.append((GovernorLimit.FOOT_LEVELLING, f"{free}_foot",
                         f"tilt {math.degrees(max(abs(rpy[0]), abs(rpy[1]))):.1f} deg"))
        # every corner above the support sole's plane, unless the sole is level
        if not level:
            R = R_SF.matrix()
            corners = self._corners[free] @ R.T                     # (4, 3) from the sole origin, S axes
            heights = p_SF[2] + corners[:, 2]
            allowed = -speed * np.clip((heights - lim.foot_corner_clearance) / band, 0.0, 1.0)
            tightest = float(allowed.max())  # the tightest corner bounds the sole's descent
            hit = v_S[2] < tightest
            if hit:
                v_S[2] = tightest
            lowering = np.cross(np.broadcast_to(w_S, corners.shape), corners)[:, 2]
            slack = v_S[2] - allowed        # >= 0
            worst = 1.0
            for k in range(4):
                if lowering[k] < -1e-12:
                    worst = min(worst, clamp(slack[k] / -lowering[k], 0.0, 1.0))
            if worst < 1.0:
                w_S = w_S * worst
            if hit or worst < 1.0:
                held.append((GovernorLimit.FOOT_CORNER_CLEARANCE, f"{free}_foot",
                             f"lowest corner {1e3 * heights.min():.0f} mm up"))
        twist[:3] = R_WS @ w_S
        twist[3:] = R_WS @ v_S
        return None
