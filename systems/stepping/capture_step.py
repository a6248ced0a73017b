"""Capture step (plain numpy): the stabilizer's stepping reflex, beyond the paper.

The paper's reflexes (section III-A) keep both feet where they are, so no push can be
survived whose capture point leaves the support polygon for good: the ZMP cannot pass
the polygon's edge (``diagrams/push_recovery.lip_push_bound``). This law, after the
emergency step of hrpsys-base's AutoBalancer and the capture-point step of Pratt et al.
2006, puts a foot down where the robot is falling. The measurements behind its gains are
in ``docs/design_notes.md``.

Capture point (instantaneous, linear inverted pendulum)::

    xi = c + v / omega,   omega = sqrt(g / c_z)

with c, v the measured CoM position and velocity (m, m/s) in W.

1. Trigger (idle): xi more than ``step.trigger`` m outside the support polygon, or
   (the early trigger) less than ``step.early_margin`` m inside its edge
   (``step.early_margin_side`` at a side edge in double support; in single support at
   most ``step.early_fraction`` of the support sole's inscribed half-width, so that a
   robot at rest on a narrow sole does not step; :func:`early_margin`)
   if the step can catch the robot there (:func:`_step_reaches`: the landed sole reaches
   ``MIN_STEP_REACH`` beyond the polygon's edge that xi is at; in single support only a
   crossover reaches beyond the support foot's outer edge, and it starts only once xi is
   less than ``crossover_margin`` m inside that edge; in double support only once xi is
   more than ``step.early_push`` m from the reference ZMP, :func:`pushed`: a push, not
   the operator's weight shift). The early trigger steps while the push still acts: just
   past the ankle's limit the robot otherwise teeters on its toes with xi a few mm in or
   out, and a lateral push toward the loaded foot is caught only by that foot stepping
   out at once. The swing foot is the free foot in single support; in double support the
   foot on the side the capture point leaves toward (the foot ahead along the lateral
   component of xi - centre of the polygon), even if it carries the weight: the robot
   falls toward it. A forward push swings the less loaded foot, the left if both carry
   the same to within ``SWING_LOAD_TIE`` (1 N), so that a symmetric stance does not leave
   the choice to rounding, which differs between machines and numpy builds. **Lift gate**
   (``step.lift_gate``): in a step from double support the foot lifts only while the
   other carries ``step.lift_load`` N, or once xi has left the support polygon
   (:func:`waiting_to_lift`, :func:`keeps_waiting`). Until then the swing's clock stays
   at 0, its foot stays a support foot of every law, and the stabilizer presses the
   stance sole onto its ground pose (``step.press`` below it, through the measured waist:
   the body tipped about the swing foot's outer edge has lifted it). A lateral push
   lifts the far foot while it still acts, and the loaded foot stepping out at once
   would leave both soles off the ground; while xi is still inside the polygon the
   robot can wait for the far foot to come down, once it is outside a wait is a fall, and
   the foot steps out (the one hop the gate allows). A follow-up step (rule 4b) waits
   for the crossed foot to carry that load too.
2. Landing point: xi predicted at the end of the swing with the ZMP pinned at the
   stance polygon's point p nearest to xi::

       xi_T = p + (xi - p) * exp(omega * step_time)

   plus ``step.overshoot`` m along xi - p (so that xi ends inside the new sole), re-aimed
   every tick until the swing sole's blend toward it is at its peak speed
   (:func:`retarget_end`). The swing sole's centre is put there, its offset from the
   stance sole's centre kept within the ellipse of semi-axes ``step.max_length`` m along
   that sole and ``step.max_width`` m across it (a lateral push needs the longer reach
   across; a long reach along slows the forward steps); beside the stance sole its
   lateral distance is kept at least ``step.min_width`` m on its own side, ahead of or
   behind it the sole lands clear of it and at most in line with it (a tandem step; never
   crossing over), and, in a step
   from double support, at least ``step.min_width_ahead`` m to its own side: the foot
   steps forward in its own track instead of toward the capture point between the feet,
   whose narrow stance rolls over downhill on a lateral slope (in single support the
   capture point is in line with the stance foot, and a wide step would miss it).

   **Crossover** (``crossover``; single support, xi within ``step.early_margin`` of, or
   beyond, the stance sole's outer side edge, beside it: :func:`crosses_over`). No step
   on the free foot's own side can hold that capture point, so the free foot crosses in
   front of the stance foot (:func:`crossover_landing_point`): its sole lands at least a
   sole length plus ``crossover_gap`` m ahead of the stance sole's centre, across at the
   predicted xi. The crossed stance's polygon reaches beyond the stance foot only ahead
   of it, so over the swing the waist leans ``crossover_lean`` m ahead
   (:func:`crossover_lean`) and the capture point follows the foot forward; up to
   ``crossover_lean_far`` m farther as the plan lies beyond what the foot can reach
   (:func:`crossover_reach_scale`: from ``crossover_far`` m across the stance sole, in
   full ``crossover_far_span`` m farther), and its heel lands up to ``crossover_gap_far``
   m farther ahead. The crossed foot lands about 9 cm across whatever it is aimed at,
   and the capture point of a larger push slides out behind its sole: only the lean
   brings it forward onto it. Aimed far across, the foot also lands short of its plan
   while the stance sole yaws (by up to 0.14 rad); the farther gap keeps the soles from
   overlapping in plan. The swing lasts ``step.crossover_time`` s and goes ahead first,
   across only once the sole is clear of the stance toe (rule 3). The hip roll's
   adduction limit (0.35 rad) bounds how far across the foot reaches: the swing ankle is
   kept within the roll range (:func:`within_hip_roll`; clamped by law 6 instead, the
   whole leg would roll and the foot land on its edge). That bound, the crossed sole's
   centre about 0.1 m beyond the stance sole's with the body rolled toward the fall,
   caps what the crossover alone can catch; a larger push needs the follow-up step
   (rule 4b).
3. Swing (``step.swing_time`` s, 0.2; a crossover ``step.crossover_time``): the sole origin moves
   on a quintic blend from where it was to the landing point (horizontally done at
   ``HORIZONTAL_FRACTION`` of the swing, so that the foot comes down vertically; in a
   crossover the part along the stance sole's axis is done at ``CROSS_AHEAD_FRACTION`` of
   that blend and the part across it starts at ``CROSS_ACROSS_START``, so that the sole
   keeps 2 cm from the stance sole), raised by an apex * sin(pi s) (:func:`swing_apex`:
   ``step.swing_height`` for a step along the stance sole, ``step.swing_height_side`` across it: a
   lateral push rolls the body over the stance foot's outer edge and lowers the swing
   hip, and a low swing would touch down on its edge at mid-swing, short of its plan;
   uphill the height follows the horizontal blend, not the swing's, so that the sole
   keeps clear of the rising ground) and ending ``step.press`` m below the stance sole's
   height, in a step from double support below the ground's height at the landing point
   (:func:`ground_height`: the plane through both soles' measured heights at the
   trigger; a foot stepping uphill on a lateral slope, aimed at the stance sole's height,
   would strike the ground at mid-swing, short of its plan); its orientation is kept. A
   swing sole loaded past ``contact_force`` after mid-swing lands where it is. Its
   ankle is kept within ``step.reach`` of the leg's length from the measured hip, and
   never higher than its path's top (:func:`within_reach`, :func:`swing_top`), and the
   waist comes down by ``step.crouch`` m over the swing (:func:`swing_crouch`) so that the
   leg reaches the landing point, never accelerating down faster than ``step.crouch_accel``
   g (:func:`bounded_crouch_peak`: the stance sole carries m (g + a_z)); from single support
   each tick only :func:`crouch_rate` of its way (:func:`next_crouch`) while the stance sole
   carries less than ``step.crouch_load`` + ``step.crouch_load_span`` of the weight
   (``crouch_swing``; from double support the lift gate has loaded it, and a crouch held
   back there while the rocking body unloads it costs the reach a large lateral push
   needs: at 78 N s in CS the ZMP is back after 1.6-1.9 s instead of 1.4 s; in a
   crossover, held back, it removes no flight and slows the crossed stance: LS lateral
   27 N s back after 1.54 s instead of 1.50 s); every joint
   command is rate limited (the stabilizer's law 6), and the swing leg's PD gets the
   command's velocity (``swing_feedforward``; without it the leg lags its command by
   kd / kp, 50 ms, and lands short).
4. Landed (at the end of the swing, or earlier once the swing sole carries more than
   ``contact_force``): both soles are taken where the sensors say they are (the stance
   sole may have slid while the body tipped about its edge) and both are support soles
   for every law of the stabilizer until the hand-over (5); a loaded sole's recorded
   pose follows the measured one. A sole that carries less than ``contact_force`` (the
   body rocking on the other foot's edge has lifted it) is commanded ``step.reach_down``
   of its measured height above its ground (the lowest its sole has been since the
   trigger, ``ground``) lower, so that it meets the ground as the body rocks back
   instead of striking it (the lowering follows that target with ``step.reach_time``,
   :func:`smooth_reach`). The map from W to the commanded waist's world
   (:func:`landed_correction`) starts at the measured body pose, so that no joint
   command jumps, then rights the body (``step.upright_time``), carries the waist above
   the CoM's rest point, the capture point at touchdown kept ``step.rest_margin`` inside
   the new polygon (``step.rest_time``, about 1 / omega: the linear inverted pendulum
   stops at its capture point with its ZMP held on it), and from there above its settle
   point (:func:`settle_point`: the point of the line between the two sole centres
   nearest the rest point, at least ``step.settle_fraction``, 0.4, of that line from
   either end, so that the body, landed on the stepping foot, is not carried to the
   middle of a long stance on that one sole; after a crossover, whose stance is narrow,
   the middle). That path is a quintic blend that ends at rest ``step.settle_time`` s
   after touchdown for a path of ``step.settle_distance`` m, scaled by the square root of
   the path's length (:func:`settle_duration`: a short path is not dragged out, a long
   one does not rock); the blend ends before the hand-over. In the last
   ``step.steer_window`` s before the hand-over, the waist's offset from the CoM is
   steered (time constant ``step.steer_time``) so that the commanded stance's CoM lies
   on the line through the sole centres, where the supervisor's reference will be (no
   jump of r_ref against the CoM). The ZMP control's reference is the ZMP of that
   planned path: the commanded stance's CoM mapped into W, minus its planned
   acceleration over omega^2 (:func:`landed_acceleration`); the ZMP control itself holds
   its waist offset from touchdown until that path is at rest. From then on the ankles
   drive the measured capture point onto it (the stabilizer's law 4, DCM feedback,
   ``stabilizer.dcm``), which damps a stance left rocking from foot to foot, each sole
   rolling on its edge in turn; the slow ZMP control alone lets it ring for a second.
4b. Follow-up step (``follow_step``; after a crossover): the crossed foot lands about
   9 cm across whatever it is aimed at, and a push beyond that leaves the capture point
   outside the crossed stance, beside the crossed foot; the body tips over that foot's
   outer edge and the stance foot, behind it, comes off the ground. Once it carries less
   than ``contact_force`` with the capture point outside the hull of both soles
   (:func:`soles_hull`), or less than ``follow_margin`` inside it (a capture point just
   inside, with the body rolled over the crossed foot, comes back only slowly), it steps
   out toward the capture point as a step from the crossed foot would (rule 2,
   ``step.swing_time``; commanded through the measured waist within the landed phase's map,
   :func:`follow_state`), which uncrosses the legs; at its touchdown it is the step's
   swing foot, the crossed foot its stance, and the landed phase starts anew (rule 4).
   The path goes back first (its toe ``FOLLOW_CLEARANCE`` behind the crossed heel,
   :func:`follow_back_off`, farther back every tick the measured crossed sole, tipped
   onto its edge, slides and yaws toward it), then across, then ahead, its apex
   ``step.follow_height`` m up (the body, rolled toward that foot, brings the ground
   closer), coming down from there on sin^2 (``follow_soft_landing``), with no vertical
   speed at its end, so that the sole does not strike the ground (on sin^2 from lift-off
   it would pass low over the crossed heel). Its foot lands under the capture point,
   the body rolled toward it and the crossed foot in the air, so the landed phase's
   settle point is kept only ``follow_settle_fraction`` (0.1) of the line between the
   sole centres from its ends (:func:`settle_point`): a path to the middle, planned for
   two feet, would ask the one loaded sole for a ZMP beyond its heel and rock the body
   over to the crossed foot and back.
5. Re-anchor (``step.reanchor_time`` s after touchdown): the step reflex publishes the
   commanded stance as a configuration of the reference model in W (``reanchor``: a
   count, q, its CoM); the RMC generator adopts it as its reference configuration and
   the supervisor goes to LBS or RBS (both feet down, the nearer one designated) with
   r_ref at that CoM, at the next tick; one tick later
   the reflex is idle again and the references are the new stance: the operator can go
   on, and another push can be caught.

The swing foot's target is in W. Since the legs are position controlled, the body's
tilt about the stance foot during the fall would carry the foot with it; the
stabilizer therefore commands the sole through the *measured* waist pose (see
:func:`through_measured_waist`).

The sole polygons are the robot description's (every function's ``robot``, default the
project's model), the legs' geometry its leg solver's (``legs``,
``systems/balance/leg_solver.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RotationMatrix

from models.robot_description import HUMANOID, RobotDescription
from systems.flat_record import FlatRecord, flat_record
from systems.balance.leg_ik import rot_z
from systems.balance.leg_solver import make_leg_solver
from systems.motion.rmc import GRAVITY
from systems.scalar import clamp
from systems.stepping.step_config import CROUCH_JERK
from systems.balance.stabilizer_laws import SIDES, support_hull, support_margin
from systems.zmp import convex_hull, distance_inside_polygon, nearest_edge, sole_centre, sole_polygon

IDLE, SWING, LANDED, REANCHOR = 0, 1, 2, 3
PHASE_NAMES = {IDLE: "idle", SWING: "swing", LANDED: "landed", REANCHOR: "re-anchor"}
SIDE_INDEX = {"left": 0, "right": 1}
#: Soles loaded within this (N) of each other in double support: a forward push swings the left foot.
SWING_LOAD_TIE = 1.0


@flat_record
@dataclass
class CaptureStepState(FlatRecord):
    """The reflex's state: phase, swing side, time in phase, swing start and landing point
    (a :class:`~systems.flat_record.FlatRecord`: ``to_vector``, ``from_vector``,
    ``columns()``, ``column(name)``, ``SIZE``)."""
    phase: int = IDLE
    side: int = 0
    t: float = 0.0              # time in the phase (s)
    p_start: np.ndarray = field(default_factory=lambda: np.zeros(3))  # swing sole origin at trigger (m, W)
    p_land: np.ndarray = field(default_factory=lambda: np.zeros(3))   # landing sole origin (m, W)
    p_waist_land: np.ndarray = field(default_factory=lambda: np.zeros(3))  # measured waist at touchdown (m)
    tilt_land: np.ndarray = field(default_factory=lambda: np.zeros(3))  # R_cmd R_meas^T at touchdown (rot. vector, rad)
    com_rest: np.ndarray = field(default_factory=lambda: np.zeros(2))     # the CoM's rest point (m, W)
    waist_offset: np.ndarray = field(default_factory=lambda: np.zeros(2))  # waist - CoM at touchdown (m)
    p_stance: np.ndarray = field(default_factory=lambda: np.zeros(3))   # stance sole origin at touchdown (m, W)
    yaw_land: np.ndarray = field(default_factory=lambda: np.zeros(2))   # [swing, stance] sole yaw at touchdown (rad)
    reanchor_ticks: int = 0     # ticks spent re-anchoring
    crouch: float = 0.0         # how far the waist is lowered after touchdown (m)
    crouch_swing: float = 0.0   # how far the waist is lowered in the swing so far (m, rule 3)
    double: int = 0             # 1: the step started from double support
    crossover: int = 0          # 1: the swing foot crosses in front of the stance foot
    ground: np.ndarray = field(default_factory=lambda: np.zeros(2))  # [left, right] lowest measured sole z since the trigger (m)
    settle_time: float = 0.0    # from touchdown until the waist's path is at rest (s, :func:`settle_duration`)
    follow: int = 0             # a crossover's follow-up step (rule 4b): 0 none, 1 swinging, 2 done
    follow_t: float = 0.0       # time in the follow-up swing (s)
    follow_start: np.ndarray = field(default_factory=lambda: np.zeros(3))  # its sole origin at its trigger (m, W)
    follow_land: np.ndarray = field(default_factory=lambda: np.zeros(3))   # its landing sole origin (m, W)
    follow_back: float = 0.0    # how far (m, <= 0) it first moves along the crossed sole's x axis
    reach: np.ndarray = field(default_factory=lambda: np.zeros(2))  # [left, right] how far each sole is lowered now (m, rule 4)
    settle_fraction: float = 0.5  # where on the line between the sole centres the CoM settles (:func:`settle_point`)
    contact_t: float = -1.0  # s since the landing sole first carried contact_force after the swing (-1: not yet)

    @property
    def swing_side(self) -> str:
        return SIDES[self.side]

    @property
    def stance_side(self) -> str:
        return other_side(self.swing_side)


@flat_record
@dataclass
class ReanchorRequest(FlatRecord):
    """The stance a capture step hands over (the step reflex's ``reanchor`` port): ``count``
    goes up by one with each request; ``q``, the reference model's positions in W
    (floating base quaternion and position, then the joints: any robot's, the default the
    project's model's); ``com`` (m, W). Flat: [count, q, com], :meth:`size_for` long."""
    count: int = 0
    q: np.ndarray = field(default_factory=lambda: np.r_[1.0, np.zeros(6 + HUMANOID.num_joints)])
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @staticmethod
    def size_for(num_positions: int) -> int:
        """The flat length of a request for a robot of ``num_positions`` generalized positions."""
        return 1 + int(num_positions) + 3

    def to_vector(self) -> np.ndarray:
        """[count, q, com] (the length follows ``q``'s)."""
        out = np.empty(self.size_for(len(self.q)))
        out[0] = self.count
        out[1:-3] = self.q
        out[-3:] = self.com
        return out

    @classmethod
    def from_vector(cls, x: np.ndarray) -> "ReanchorRequest":
        """The request :meth:`to_vector` wrote, for any robot (``q`` is what lies between)."""
        x = np.asarray(x, float)
        return cls(count=int(round(float(x[0]))), q=x[1:-3].copy(), com=x[-3:].copy())


#: The project's model's request length.
REANCHOR_SIZE = ReanchorRequest.SIZE


def other_side(side: str) -> str:
    """The other foot: ``right`` for ``left`` and the reverse."""
    return "right" if side == "left" else "left"


def capture_point(com: np.ndarray, com_velocity: np.ndarray, z_ground: float = 0.0) -> tuple[np.ndarray, float]:
    """(xi (2, m), omega (1/s)) of the linear inverted pendulum at the measured CoM."""
    omega = math.sqrt(GRAVITY / max(float(com[2]) - z_ground, 0.1))
    return np.asarray(com[:2], float) + np.asarray(com_velocity[:2], float) / omega, omega


def nearest_point_in_polygon(p: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The point of the convex polygon ``corners`` (counter-clockwise) nearest to ``p``."""
    p = np.asarray(p, float)
    if distance_inside_polygon(p, corners) >= 0.0:
        return p.copy()
    best, best_d = None, np.inf
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        ab = b - a
        s = min(max(float((p - a) @ ab / (ab @ ab)), 0.0), 1.0)
        q = a + s * ab
        d = float(np.hypot(*(p - q)))
        if d < best_d:
            best, best_d = q, d
    return best


def choose_swing_side(xi: np.ndarray, support: dict, p_WS: dict, R_WS: dict, fz: dict,
                      robot: RobotDescription = HUMANOID) -> str:
    """The foot to step with (see the module docstring, rule 1)."""
    free = [s for s in SIDES if not support[s]]
    if len(free) == 1:
        return free[0]
    centres = {s: sole_centre(s, p_WS[s], R_WS[s], robot) for s in SIDES}
    mid = 0.5 * (centres["left"] + centres["right"])
    across = centres["left"] - centres["right"]
    lateral = float((xi - mid) @ across) / float(across @ across)
    if abs(lateral) > 0.5:       # beyond a sole centre sideways: that foot steps out
        return "left" if lateral > 0 else "right"
    if abs(fz["left"] - fz["right"]) < SWING_LOAD_TIE:
        return "left"           # a symmetric stance: not a choice left to rounding
    return "left" if fz["left"] < fz["right"] else "right"


def predicted_capture_point(xi: np.ndarray, omega: float, stance: str, p_WS: dict, R_WS: dict, *,
                            step_time: float, overshoot: float, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """xi (2, m, W) after ``step_time`` s with the ZMP pinned at the stance sole's point
    nearest to it, plus ``overshoot`` m along the way it goes (rule 2)."""
    p = nearest_point_in_polygon(xi, sole_polygon(stance, p_WS[stance], R_WS[stance], robot))
    out = np.asarray(xi, float) - p
    xi_T = p + out * math.exp(omega * step_time)
    norm = float(np.hypot(*out))
    if norm > 1e-9:
        xi_T = xi_T + overshoot * out / norm
    return xi_T


def landing_point(xi: np.ndarray, omega: float, side: str, stance: str, p_WS: dict, R_WS: dict,
                  *, step_time: float, overshoot: float, max_length: float, min_width: float,
                  min_gap: float = 0.02, width_ahead: float = 0.0, max_width: float | None = None,
                  robot: RobotDescription = HUMANOID) -> np.ndarray:
    """The swing sole's *centre* (2, m, W) at landing (rule 2). Its offset from the stance
    sole's centre, in that sole's axes, is kept within the ellipse of semi-axes
    ``max_length`` (along the sole) and ``max_width`` (across; default ``max_length``)."""
    xi_T = predicted_capture_point(xi, omega, stance, p_WS, R_WS, step_time=step_time, overshoot=overshoot,
                                   robot=robot)
    R = R_WS[stance][:2, :2]
    c_stance = sole_centre(stance, p_WS[stance], R_WS[stance], robot)
    local = R.T @ (xi_T - c_stance)              # in the stance sole's axes
    reach = float(np.hypot(local[0] / max_length, local[1] / (max_length if max_width is None else max_width)))
    if reach > 1.0:
        local /= reach
    sign = 1.0 if side == "left" else -1.0        # the swing foot's side of the stance foot
    sole_length = robot.sole_x[1] - robot.sole_x[0]
    if abs(local[0]) > 0.5 * sole_length:
        # ahead of or behind the stance sole: clear of it, in line with it at most (no crossing)
        local[0] = math.copysign(max(abs(local[0]), sole_length + min_gap), local[0])
        local[1] = sign * max(sign * local[1], width_ahead)
    else:
        # beside the stance sole: keep the width (the soles would collide)
        local[1] = sign * max(sign * local[1], min_width)
    return c_stance + R @ local


def crosses_over(xi: np.ndarray, side: str, stance: str, p_WS: dict, R_WS: dict, margin: float,
                 robot: RobotDescription = HUMANOID) -> bool:
    """Whether ``xi`` is less than ``margin`` m inside (or beyond) the stance sole's outer
    side edge, the one away from the swing foot ``side``, and beside the sole: only a
    crossover step can catch it (rule 2)."""
    R = R_WS[stance][:2, :2]
    local = R.T @ (np.asarray(xi, float) - sole_centre(stance, p_WS[stance], R_WS[stance], robot))
    sign = 1.0 if side == "left" else -1.0
    half_width = 0.5 * (robot.sole_y[stance][1] - robot.sole_y[stance][0])
    half_length = 0.5 * (robot.sole_x[1] - robot.sole_x[0])
    return -sign * local[1] > half_width - margin and abs(local[0]) < half_length + margin


def crossover_landing_point(xi: np.ndarray, omega: float, side: str, stance: str, p_WS: dict, R_WS: dict,
                            *, step_time: float, overshoot: float, max_length: float, gap: float,
                            robot: RobotDescription = HUMANOID) -> np.ndarray:
    """The swing sole's *centre* (2, m, W) at landing in a crossover (rule 2): xi predicted
    as for any step, plus ``overshoot``; the sole at least its length plus ``gap`` m ahead
    of the stance sole's centre, so that it clears that foot."""
    xi_T = predicted_capture_point(xi, omega, stance, p_WS, R_WS, step_time=step_time, overshoot=overshoot,
                                   robot=robot)
    R = R_WS[stance][:2, :2]
    c_stance = sole_centre(stance, p_WS[stance], R_WS[stance], robot)
    local = R.T @ (xi_T - c_stance)
    local[0] = max(local[0], robot.sole_x[1] - robot.sole_x[0] + gap)
    if np.hypot(*local) > max_length:        # shorter across, never less far ahead
        local[1] = math.copysign(math.sqrt(max(max_length ** 2 - local[0] ** 2, 0.0)), local[1])
    return c_stance + R @ local


def swing_position(state: CaptureStepState, step_time: float, step_height: float, soft: bool = False) -> np.ndarray:
    """The swing sole origin (3, m, W) at ``state.t`` (rule 3): the horizontal blend ends
    at ``HORIZONTAL_FRACTION`` of the swing, so that the foot comes down vertically. In a
    crossover the foot first moves ahead (done at ``CROSS_AHEAD_FRACTION`` of the
    horizontal blend) and only then across (from ``CROSS_ACROSS_START``), so that it passes
    in front of the stance foot; in a follow-up swing (``state.follow``, rule 4b) across
    first, then ahead, so that it passes behind the crossed foot's heel. "Ahead" and
    "across" are along and across the stance sole (``state.yaw_land[1]``). The height is
    raised by ``step_height`` sin(pi s); ``soft``, by sin^2(pi s) after the apex (the same
    rise, and the sole comes down with no vertical speed: a follow-up swing, rule 4b)."""
    s = min(max(state.t / step_time, 0.0), 1.0)
    h = min(s / HORIZONTAL_FRACTION, 1.0)
    p = state.p_start + _quintic(h) * (state.p_land - state.p_start)
    if state.crossover or state.follow:
        d = state.p_land[:2] - state.p_start[:2]
        # "ahead" and "across" in the stance sole's axes: the landing sole's yaw is the start's
        u = np.array([math.cos(state.yaw_land[1]), math.sin(state.yaw_land[1])])
        along = float(d @ u)
        if state.follow:
            back = _blend(h, 0.0, FOLLOW_BACK_END)
            across, ahead = _blend(h, FOLLOW_ACROSS[0], FOLLOW_ACROSS[1]), _blend(h, FOLLOW_AHEAD_START, 1.0)
            p[:2] = (state.p_start[:2] + (back * state.follow_back + ahead * (along - state.follow_back)) * u
                     + across * (d - along * u))
        else:
            ahead, across = _blend(h, 0.0, CROSS_AHEAD_FRACTION), _blend(h, CROSS_ACROSS_START, 1.0)
            p[:2] = state.p_start[:2] + ahead * along * u + across * (d - along * u)
    bump = math.sin(math.pi * s)
    if soft and s > 0.5:
        bump = bump ** 2      # the same rise; comes down with no vertical speed
    rise = state.p_land[2] - state.p_start[2]
    # uphill the height follows the horizontal blend: lagging it, the sole of a wide step
    # up a slope would pass below the rising ground and strike it short
    p[2] = state.p_start[2] + _quintic(h if rise > 0.0 else s) * rise + step_height * bump
    return p


def swing_apex(state: CaptureStepState, step_height: float, step_height_side: float) -> float:
    """A swing's apex (m, rule 3): ``step_height`` for a step along the stance sole,
    ``step_height_side`` for one across it, in between by the square of the share of the
    step (start to landing) across that sole; a crossover keeps ``step_height``. A push
    to the side rolls the body about the stance sole's outer edge, which lowers the swing
    hip: a low swing comes down on its edge at mid-swing, short of its plan, or strikes
    the rising ground of a slope's uphill steps."""
    if state.crossover:
        return step_height
    d = np.asarray(state.p_land[:2], float) - np.asarray(state.p_start[:2], float)
    across = np.array([-math.sin(state.yaw_land[1]), math.cos(state.yaw_land[1])])
    return step_height + (step_height_side - step_height) * float(d @ across) ** 2 / max(float(d @ d),
                                                                                         SHORT_STEP ** 2)


#: A step shorter than this (m) puts the foot down about where it is: its direction says
#: nothing of the body's roll, and the share across it, weighting the apex, would swing
#: between the two heights as each tick's re-aimed landing turns it (a 7 mm drop of the
#: sole in one tick, whose reaction on the swing leg's feed-forward unloads the stance
#: sole); below it the share is of this length instead, and the apex tends to
#: ``step_height`` as the step vanishes.
SHORT_STEP = 0.05


HORIZONTAL_FRACTION = 0.75
CROSS_AHEAD_FRACTION = 0.6
CROSS_ACROSS_START = 0.4
#: A follow-up swing's blends (fractions of the horizontal blend): back clear of the
#: crossed heel, across, then ahead (rule 4b)
FOLLOW_BACK_END = 0.3
FOLLOW_ACROSS = (0.15, 0.7)
FOLLOW_AHEAD_START = 0.6
#: m: the follow-up sole's toe is first moved this far behind the crossed sole's heel
FOLLOW_CLEARANCE = 0.05


def _blend(h: float, start: float, end: float) -> float:
    """The quintic from 0 at ``h = start`` to 1 at ``h = end``."""
    return _quintic(min(max((h - start) / (end - start), 0.0), 1.0))


def _quintic(s: float) -> float:
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def within_reach(p_hip: np.ndarray, p_ankle: np.ndarray, reach: float, z_max: float = math.inf) -> np.ndarray:
    """``p_ankle`` (3, m) moved toward ``p_hip`` along the line between them until it is
    at most ``reach`` m from it; unchanged if it already is. Near full stretch the knee's
    angle is arccos of a quantity near 1, and its rate diverges: a swing aimed beyond the
    leg's reach commands the knee at up to 40 rad/s.

    A point so moved is never higher than ``z_max`` (m, W): above it, the ankle is taken
    at ``z_max`` on the sphere of radius ``reach`` about the hip, in the vertical plane
    through the hip and ``p_ankle``. A landing far ahead lies beyond the leg's reach for
    most of the swing, and along the line to the hip the sole would rise to three times
    its planned apex and come down fast at the swing's end; the leg's downward swing
    then takes its weight off the stance foot, and no foot carries the robot (a forward
    capture step after 50-90 N s in double support). Held at ``z_max``, the sole waits
    low until the body, falling toward the landing, brings it within reach."""
    d = np.asarray(p_ankle, float) - np.asarray(p_hip, float)
    norm = float(np.linalg.norm(d))
    if norm <= reach:
        return np.asarray(p_ankle, float).copy()
    p = np.asarray(p_hip, float) + d * (reach / norm)
    dz = z_max - float(p_hip[2])
    if p[2] <= z_max or abs(dz) >= reach:
        return p
    k = math.sqrt(reach * reach - dz * dz) / max(math.hypot(d[0], d[1]), 1e-12)
    return np.asarray(p_hip, float) + np.array([d[0] * k, d[1] * k, dz])


def swing_top(state: CaptureStepState, apex: float) -> float:
    """The highest point (m, W) of a swing sole's path of apex ``apex`` m: the higher of
    its start and landing plus the apex (:func:`swing_position`)."""
    return max(float(state.p_start[2]), float(state.p_land[2])) + apex


def within_hip_roll(p_hip: np.ndarray, R_WB: np.ndarray, p_ankle: np.ndarray, roll_range) -> np.ndarray:
    """``p_ankle`` (3, m) moved sideways, in the waist's axes ``R_WB``, until the leg's roll
    from ``p_hip`` is within ``roll_range`` = (lower, upper) (rad; the hip roll joint's
    range, with the hip yaw at zero). Beyond it law 6 clamps the hip roll and the whole
    leg, the sole with it, rolls: a crossover foot clamped so lands on its edge (0.2
    rad) and bounces off."""
    d = np.asarray(R_WB).T @ (np.asarray(p_ankle, float) - p_hip)
    roll = math.atan2(d[1], -d[2])
    clamped = min(max(roll, roll_range[0]), roll_range[1])
    if clamped == roll:
        return np.asarray(p_ankle, float).copy()
    d[1] = -d[2] * math.tan(clamped)
    return np.asarray(p_hip, float) + np.asarray(R_WB) @ d


def crossover_lean(state: CaptureStepState, step_time: float, lean: float) -> np.ndarray:
    """How far (3, m) the commanded waist is moved ahead, along the stance sole's x axis,
    at ``state.t`` of a crossover's swing: ``lean`` on a quintic. The crossed foot lands
    a sole length ahead; without the lean the capture point stays behind that sole."""
    yaw = state.yaw_land[1]
    return lean * _quintic(min(max(state.t / step_time, 0.0), 1.0)) * np.array([math.cos(yaw), math.sin(yaw), 0.0])


def crossover_reach_scale(p_land, p_WS_stance, R_WS_stance, start: float, span: float) -> float:
    """How far (0-1) a crossover's plan lies beyond the crossing leg's plain reach: the
    landing sole origin ``p_land``'s distance across the stance sole (its y axis, m) from
    the stance sole origin, ``start`` m -> 0, ``start + span`` m -> 1 (rule 2). The crossed
    foot lands about 9 cm across whatever it is aimed at (the hip roll's limit); the plan
    goes on growing with the push."""
    d = np.asarray(R_WS_stance)[:2, :2].T @ (np.asarray(p_land, float)[:2] - np.asarray(p_WS_stance, float)[:2])
    return min(max((abs(float(d[1])) - start) / span, 0.0), 1.0)


def swing_crouch(state: CaptureStepState, step_time: float, crouch: float, max_accel: float = 0.0) -> float:
    """How far (m) the commanded waist is planned to be lowered at ``state.t`` of the
    swing, so that the swing leg reaches farther forward (:func:`crouch_rate` slows it
    down): ``crouch`` over ``step_time`` on a quintic, or, where the quintic would
    accelerate the waist down faster than ``max_accel`` (m/s^2; 0: no bound), on
    :func:`bounded_crouch` (:func:`bounded_crouch_peak`)."""
    s = min(max(state.t / step_time, 0.0), 1.0)
    peak = bounded_crouch_peak(crouch, step_time, max_accel)
    return crouch * (_quintic(s) if peak is None else bounded_crouch(s, peak))


#: the quintic blend's peak acceleration and its jerk at the start, over a unit distance and duration
QUINTIC_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)
QUINTIC_START_JERK = CROUCH_JERK


def bounded_crouch_peak(crouch: float, step_time: float, max_accel: float) -> float | None:
    """The peak acceleration (per unit distance and duration) of :func:`bounded_crouch`,
    ``max_accel`` (m/s^2) ``step_time``^2 / ``crouch``; None (the quintic) where the
    quintic's own peak, 5.77 ``crouch`` / ``step_time``^2, is within ``max_accel`` or
    ``max_accel`` is 0. The stance sole carries m (g + a_z): a waist commanded down at the
    quintic's 0.9 g (6 cm in 0.2 s), with the leg's tracking lag on top, unloads it while
    the swing foot is in the air. Braking the crouch only loads the stance sole more."""
    if max_accel <= 0.0 or crouch <= 0.0 or QUINTIC_PEAK_ACCELERATION * crouch <= max_accel * step_time ** 2:
        return None
    return max_accel * step_time ** 2 / crouch


def bounded_crouch_phases(peak: float) -> tuple:
    """The (duration, jerk) phases (per unit distance and duration) of :func:`bounded_crouch`
    with acceleration ``peak``: the jerk ramps at the quintic's starting jerk (60) to
    ``peak``, holds it until the speed is 2, ramps back to 0 (together ``2 / peak + peak /
    60`` of the swing, :func:`bounded_crouch_share`); then brakes on a triangle over the
    rest, to rest at 1. The speed of each part is symmetric about its middle, so the crouch
    has gone that share of its way when it starts braking."""
    ramp = peak / QUINTIC_START_JERK
    accelerating = bounded_crouch_share(peak)
    half_brake = 0.5 * (1.0 - accelerating)
    brake_jerk = 2.0 / half_brake ** 2
    return ((ramp, QUINTIC_START_JERK), (accelerating - 2.0 * ramp, 0.0), (ramp, -QUINTIC_START_JERK),
            (half_brake, -brake_jerk), (half_brake, brake_jerk))


def bounded_crouch_share(peak: float) -> float:
    """The share of the swing over which :func:`bounded_crouch` with acceleration ``peak``
    accelerates the waist down."""
    return 2.0 / peak + peak / QUINTIC_START_JERK


def bounded_crouch(s: float, peak: float) -> float:
    """The crouch's share (0 -> 1) at ``s`` (0 -> 1) of the swing, accelerating down at
    most ``peak`` (per unit distance and duration; :func:`bounded_crouch_phases`); its
    speed peaks at 2 (the quintic's: 1.875), its braking is harder than its acceleration."""
    p = v = a = 0.0
    for duration, jerk in bounded_crouch_phases(peak):
        if s <= duration:
            return p + s * (v + s * (a / 2.0 + s * jerk / 6.0))
        p += duration * (v + duration * (a / 2.0 + duration * jerk / 6.0))
        v += duration * (a + duration * jerk / 2.0)
        a += duration * jerk
        s -= duration
    return 1.0


def crouch_peak_speed(crouch: float, step_time: float, max_accel: float) -> float:
    """The planned crouch's peak speed (m/s, :func:`swing_crouch`)."""
    peak = QUINTIC_PEAK_SPEED if bounded_crouch_peak(crouch, step_time, max_accel) is None else 2.0
    return peak * crouch / step_time


def next_crouch(crouch_now: float, planned: float, rate: float, peak_speed: float, dt: float) -> float:
    """The commanded waist's crouch (m) after this tick (rule 3): ``rate``
    (:func:`crouch_rate`) of its way from ``crouch_now`` to the ``planned`` one
    (:func:`swing_crouch`), and no faster than the plan's ``peak_speed`` (m/s,
    :func:`crouch_peak_speed`, over ``dt`` s): a crouch held back by an unloaded stance
    sole catches up without a jump. On the plan and with ``rate`` 1 it is the plan."""
    return crouch_now + rate * min(planned - crouch_now, peak_speed * dt)


#: the peak speed of the minimum-jerk blend over a unit distance and duration
QUINTIC_PEAK_SPEED = 1.875


def crouch_rate(fz_stance: float, weight: float, load: float, span: float) -> float:
    """How much (in [0, 1]) of its remaining way to the planned crouch the commanded waist
    goes this tick (rule 3): none while the stance sole carries less than ``load`` of
    the ``weight`` (N), all from ``load + span`` of it on, linearly between; 1 with
    ``load`` 0. Lowering the waist faster than the body falls unloads the stance leg: at
    the planned quintic's peak (0.9 g for 6 cm in 0.2 s) the stance sole of a push from
    single support, already on its toe or edge, leaves the ground with the swing sole."""
    if load <= 0.0:
        return 1.0
    return min(max((fz_stance / weight - load) / span, 0.0), 1.0)


def through_measured_waist(p_WB_cmd, R_WB_cmd, p_WB_meas, R_WB_meas, p_WS_target, R_WS_target):
    """The sole pose to command, in the commanded waist's world, that puts the sole at the
    target in W when the legs track: X_cmd = X_WB_cmd X_WB_meas^-1 X_WS_target."""
    R_rel = R_WB_meas.T @ R_WS_target
    p_rel = R_WB_meas.T @ (np.asarray(p_WS_target) - p_WB_meas)
    return np.asarray(p_WB_cmd) + R_WB_cmd @ p_rel, R_WB_cmd @ R_rel


def _landing_origin(gains, xi, omega, side, inp, time_left, double: bool, crossover: bool = False,
                    robot: RobotDescription = HUMANOID) -> np.ndarray:
    stance = other_side(side)
    if crossover:
        def centre_at(gap):
            return crossover_landing_point(xi, omega, side, stance, inp.p_WS, inp.R_WS, step_time=time_left,
                                           overshoot=gains.step.overshoot, max_length=gains.step.max_length, gap=gap,
                                           robot=robot)
        centre = centre_at(gains.step.crossover_gap)
        # aimed far across, the sole lands short of its plan and the stance sole yaws:
        # it lands farther ahead, clear of the stance toe
        origin = centre - inp.R_WS[side][:2, :2] @ robot.sole_center(side)
        far = crossover_reach_scale(origin, inp.p_WS[stance], inp.R_WS[stance],
                                    gains.step.crossover_far, gains.step.crossover_far_span)
        if far > 0.0:
            centre = centre_at(gains.step.crossover_gap + far * gains.step.crossover_gap_far)
    else:
        centre = landing_point(xi, omega, side, stance, inp.p_WS, inp.R_WS, step_time=time_left,
                               overshoot=gains.step.overshoot, max_length=gains.step.max_length,
                               max_width=gains.step.max_width, min_width=gains.step.min_width,
                               width_ahead=gains.step.min_width_ahead if double else 0.0, robot=robot)
    R = inp.R_WS[side]
    return np.r_[centre - R[:2, :2] @ robot.sole_center(side), inp.p_WS[stance][2] - gains.step.press]


def _step_plan(gains, xi, omega, inp, double: bool, robot: RobotDescription) -> tuple[str, bool, np.ndarray]:
    """(swing side, crossover, landing sole origin) of a step triggered now (rules 1 and
    2), from double support if ``double``."""
    fz = {s: float(inp.wrench[s][5]) for s in SIDES}
    side = choose_swing_side(xi, inp.support, inp.p_WS, inp.R_WS, fz, robot)
    crossover = (gains.step.crossover and not double
                 and crosses_over(xi, side, other_side(side), inp.p_WS, inp.R_WS, gains.step.early_margin, robot))
    return side, crossover, _landing_origin(gains, xi, omega, side, inp, swing_duration(gains, crossover),
                                            double, crossover, robot)


def waiting_to_lift(state: CaptureStepState, gains) -> bool:
    """Whether a swing from double support has not started yet under the lift gate: its
    foot is still down, waiting for the stance sole to carry the lift load (the
    stabilizer presses that sole onto the ground). In single support the stance sole
    carries the robot already."""
    return gains.step.lift_gate and state.phase == SWING and state.t == 0.0 and bool(state.double)


def keeps_waiting(gains, state: CaptureStepState, inp, com: np.ndarray, com_velocity: np.ndarray,
                  robot: RobotDescription = HUMANOID) -> bool:
    """Whether a swing waiting to lift waits another tick (rule 1): the stance sole
    carries less than ``step.lift_load`` and xi is still inside the support polygon of
    both soles (outside it the robot falls unless the foot steps out now)."""
    if not waiting_to_lift(state, gains) or float(inp.wrench[state.stance_side][5]) >= lift_load(gains):
        return False
    xi, _ = capture_point(com, com_velocity, z_ground=inp.p_WS[state.stance_side][2])
    return support_margin(xi, inp, robot) > 0.0


def lift_load(gains) -> float:
    """The least normal force (N) the stance sole must carry for a foot to lift
    (``step.lift_load`` if ``step.lift_gate``, else 0)."""
    return gains.step.lift_load if gains.step.lift_gate else 0.0


def swing_duration(gains, crossover: bool) -> float:
    """The swing's duration (s): ``step.crossover_time`` for a crossover, else ``step.swing_time``."""
    return gains.step.crossover_time if crossover else gains.step.swing_time


#: A step on the early trigger must put the landed sole this far (m) beyond the edge xi is at.
MIN_STEP_REACH = 0.05


def _step_reaches(xi, side: str, p_land, inp, robot: RobotDescription) -> bool:
    """Whether a step landing at ``p_land`` can catch a capture point ``xi`` near the
    support polygon's edge: the landed sole reaches ``MIN_STEP_REACH`` beyond the edge
    nearest to xi (a lateral push toward the support foot in single support, which only a
    crossover could catch, is left to the ankles)."""
    a, normal_in, _ = nearest_edge(xi, support_hull(inp, robot))
    reach = max(float((a - c) @ normal_in) for c in sole_polygon(side, p_land, inp.R_WS[side], robot))
    return reach > MIN_STEP_REACH


def early_margin(gains, xi: np.ndarray, inp, double: bool, robot: RobotDescription = HUMANOID) -> float:
    """The early trigger's margin (m): ``step.early_margin``, or in double support with
    xi nearest a side edge of the polygon (its inward normal within 45 deg of the soles'
    y axis: a lateral push) ``step.early_margin_side``. A lateral push's moment tips the
    body onto the outer edge of the foot it goes toward and lifts the other foot; once
    that is off the ground the loaded foot cannot step, and the body rides the push out
    on the edge and rocks back onto the other foot's edge, slower than a step would catch
    it. A forward push lifts no foot.

    In single support the margin is at most ``step.early_fraction`` of the support sole's
    inscribed half-width (:func:`sole_inradius`): the capture point of a robot at rest
    lies near the sole's centre, give or take the offset between the measured and the
    reference sole and the operator's lean, and on a narrow sole (JVRC-1's is 84 mm wide)
    an early margin of 30 mm would leave it 12 mm from a step nobody asked for."""
    if not double:
        side = next(s for s in SIDES if inp.support[s])
        return min(gains.step.early_margin, gains.step.early_fraction * sole_inradius(side, robot))
    _, normal_in, _ = nearest_edge(xi, support_hull(inp, robot))
    y_axis = sum(inp.R_WS[s][:2, 1] for s in SIDES)
    y_axis = y_axis / max(float(np.hypot(*y_axis)), 1e-9)
    side = normal_in is not None and abs(float(normal_in @ y_axis)) > math.sqrt(0.5)
    return gains.step.early_margin_side if side else gains.step.early_margin


def sole_inradius(side: str, robot: RobotDescription = HUMANOID) -> float:
    """Half the smaller side (m) of ``robot``'s ``side`` sole rectangle: how deep inside
    the sole its deepest point lies."""
    y_lo, y_hi = robot.sole_y[side]
    return 0.5 * min(robot.sole_x[1] - robot.sole_x[0], y_hi - y_lo)


def pushed(gains, xi: np.ndarray, inp) -> bool:
    """Whether the capture point ``xi`` (m, W) is more than ``step.early_push`` m from the
    reference ZMP: a push, not the operator's weight shift onto one foot, which carries
    xi near that sole's outer edge along with the reference. In double support the early
    trigger waits for it."""
    return float(np.hypot(*(np.asarray(xi, float) - np.asarray(inp.zmp_ref, float)))) > gains.step.early_push


def update(gains, state: CaptureStepState, inp, com: np.ndarray, com_velocity: np.ndarray,
           dt: float, robot: RobotDescription = HUMANOID) -> CaptureStepState:
    """One tick of the reflex (``gains``: the StabilizerGains; ``inp``: StabilizerInputs
    with the reference sole poses; ``robot``: whose soles). Returns the new state
    (``state`` itself when idle and nothing triggers); the input is not modified.
    The landing point is re-aimed every tick during the first ``retarget_fraction`` of
    the swing (the push may still be acting when the step starts)."""
    if not gains.step.enabled:
        return CaptureStepState()
    if state.phase == IDLE:
        support = inp.support
        if not any(support.values()):
            return state
        stance_sides = [s for s in SIDES if support[s]]
        xi, omega = capture_point(com, com_velocity, z_ground=min(inp.p_WS[s][2] for s in stance_sides))
        # the hull of the support soles is cached (they stand still for many ticks)
        margin = support_margin(xi, inp, robot)
        double = all(support.values())
        # early_margin walks the hull again: only near an edge
        if (margin >= max(gains.step.early_margin, gains.step.early_margin_side)
                or margin >= early_margin(gains, xi, inp, double, robot)):
            return state
        if margin > -gains.step.trigger and double and not pushed(gains, xi, inp):
            return state
        side, crossover, p_land = _step_plan(gains, xi, omega, inp, double, robot)
        if margin > -gains.step.trigger and not _step_reaches(xi, side, p_land, inp, robot):
            return state
        if crossover and margin > gains.step.crossover_margin:
            return state
        stance = other_side(side)
        yaw = [math.atan2(inp.R_WS[s][1, 0], inp.R_WS[s][0, 0]) for s in (side, stance)]
        return CaptureStepState(phase=SWING, side=SIDE_INDEX[side], t=0.0,
                                p_start=np.asarray(inp.p_WS[side], float).copy(), p_land=p_land,
                                yaw_land=np.array(yaw), double=int(double), crossover=int(crossover))
    new = CaptureStepState.from_vector(state.to_vector())
    new.t = state.t + dt
    if state.phase == LANDED:
        if state.contact_t >= 0.0:
            new.contact_t = state.contact_t + dt
        elif float(inp.wrench[state.swing_side][5]) > gains.contact_force:
            new.contact_t = 0.0
    if state.phase == LANDED and state.crossover and gains.step.follow_step:
        _follow_up(gains, state, new, inp, com, com_velocity, dt, robot)
        if new.follow == 1 or new.follow != state.follow:
            return new
    if state.phase == LANDED and new.t >= gains.step.reanchor_time:
        new.phase, new.reanchor_ticks = REANCHOR, 0       # this tick publishes the request
    elif state.phase == REANCHOR:
        if state.reanchor_ticks >= 1:
            return CaptureStepState()  # the references are the new stance since this tick
        new.reanchor_ticks = state.reanchor_ticks + 1      # the others adopt it this tick
    if state.phase == SWING:
        duration = swing_duration(gains, state.crossover)
        if keeps_waiting(gains, state, inp, com, com_velocity, robot):
            new.t = 0.0     # the stance sole is pressed onto the ground first (waiting_to_lift)
        if new.t < retarget_end(state) * duration:
            xi, omega = capture_point(com, com_velocity, z_ground=inp.p_WS[state.stance_side][2])
            new.p_land = _landing_origin(gains, xi, omega, state.swing_side, inp, duration - new.t,
                                         bool(state.double), bool(state.crossover), robot)
            if state.double:
                # state.ground: both soles' measured heights at the trigger (from the tick
                # after it on)
                new.p_land[2] = ground_height(new.p_land[:2], inp.p_WS, state.ground,
                                              state.stance_side) - gains.step.press
        touched = (new.t > 0.5 * duration
                   and float(inp.wrench[state.swing_side][5]) > gains.contact_force)
        if touched:     # early touchdown (the body leant toward the foot): land where it is
            new.p_land = swing_position(state, duration, 0.0)
            new.p_land[2] = state.p_land[2]
        if touched or new.t >= duration:
            new.phase, new.t = LANDED, 0.0
    return new


def retarget_end(state: CaptureStepState) -> float:
    """The fraction of a swing (rule 2) up to which its landing is re-aimed every tick:
    until the sole's blend toward the landing (:func:`swing_position`) is at its peak
    speed, half way through the horizontal blend. Past that peak the sole decelerates,
    the stance leg takes that deceleration's reaction as a ground force against the
    body's motion, and the capture point measured from the whole body moves back toward
    the stance foot: re-aimed there, the landing would follow the swing leg's own braking,
    turning the sole's path back in mid-flight (3 cm within 15 ms after a 32 N s lateral
    push); the path's kink, fed forward to the swing leg, kicks it down and unloads the
    stance sole. A crossover is re-aimed through ``CROSSOVER_RETARGET_FRACTION`` of its
    longer swing, past the peak of its blend across (0.525): held from that peak, LS 28 N s
    toward the support foot falls."""
    if state.crossover:
        return CROSSOVER_RETARGET_FRACTION
    return 0.5 * HORIZONTAL_FRACTION


CROSSOVER_RETARGET_FRACTION = 0.6


def ground_height(p_xy, p_WS: dict, z_soles, stance: str) -> float:
    """The ground's height (m) at ``p_xy`` (m, W) where a step from double support lands
    (rule 3): on the plane through both soles' measured heights ``z_soles`` ([left, right],
    m) at their origins ``p_WS`` (xy, m), sloped along the line between them and level
    across it (two soles measure no more), from the ``stance`` sole's height."""
    c = {s: np.asarray(p_WS[s][:2], float) for s in SIDES}
    z = {s: float(z_soles[SIDE_INDEX[s]]) for s in SIDES}
    seg = c["left"] - c["right"]
    gradient = (z["left"] - z["right"]) * seg / float(seg @ seg)
    return z[stance] + float(gradient @ (np.asarray(p_xy, float) - c[stance]))


def landed_soles(state: CaptureStepState) -> tuple[dict, dict]:
    """(p_WS, R_WS) of both soles as recorded at touchdown (rule 4): the swing side's
    ``p_land``, the stance side's ``p_stance``, each turned by its ``yaw_land``."""
    p = {state.swing_side: state.p_land, state.stance_side: state.p_stance}
    R = {state.swing_side: rot_z(state.yaw_land[0]), state.stance_side: rot_z(state.yaw_land[1])}
    return p, R


def _in_crossed_stance(state: CaptureStepState, com: np.ndarray, com_velocity: np.ndarray,
                       robot: RobotDescription):
    """(xi, omega, how far xi is inside the hull of both landed soles, m) after a crossover."""
    p_WS, R_WS = landed_soles(state)
    xi, omega = capture_point(com, com_velocity, z_ground=p_WS[state.swing_side][2])
    return xi, omega, distance_inside_polygon(xi, soles_hull(p_WS, R_WS, robot))


def follow_back_off(side: str, p_start, R_start, crossed: str, p_crossed, R_crossed,
                    robot: RobotDescription = HUMANOID) -> float:
    """How far (m, <= 0) a follow-up swing first moves along the crossed sole's x axis so
    that its toe, from the sole pose (``p_start``, ``R_start``), is ``FOLLOW_CLEARANCE``
    behind the crossed sole's heel (rule 4b)."""
    u = np.asarray(R_crossed)[:2, 0]
    heel = min(float(c @ u) for c in sole_polygon(crossed, p_crossed, R_crossed, robot))
    toe = max(float(c @ u) for c in sole_polygon(side, p_start, R_start, robot))
    return min(0.0, heel - FOLLOW_CLEARANCE - toe)


def follow_state(state: CaptureStepState) -> CaptureStepState:
    """The follow-up swing as a swing of its own, for :func:`swing_position`."""
    return CaptureStepState(phase=SWING, side=SIDE_INDEX[state.stance_side], t=state.follow_t,
                            p_start=state.follow_start, p_land=state.follow_land, follow=1,
                            follow_back=state.follow_back,
                            yaw_land=np.array([state.yaw_land[1], state.yaw_land[0]]))


class _Soles:
    def __init__(self, p_WS, R_WS):
        self.p_WS, self.R_WS = p_WS, R_WS


def _follow_up(gains, state: CaptureStepState, new: CaptureStepState, inp, com, com_velocity, dt: float,
               robot: RobotDescription) -> None:
    """Rule 4b, in place on ``new``: after a crossover's touchdown the capture point of a
    push beyond the crossing leg's reach is still outside the crossed stance, beside the
    crossed foot, and the body tips over that foot's outer edge; the stance foot, behind
    the crossed one, has come off the ground. It steps out (``step.swing_time``), toward the
    capture point, as a step from the crossed foot would (rule 2), which uncrosses the
    legs; at its touchdown it is the step's swing foot and the landed phase starts anew."""
    side = state.stance_side
    fz = float(inp.wrench[side][5])
    if state.follow == 0:
        p_WS, R_WS = landed_soles(state)
        if fz >= gains.contact_force or float(inp.wrench[state.swing_side][5]) < lift_load(gains):
            return
        xi, omega, inside = _in_crossed_stance(state, com, com_velocity, robot)
        # outside, or within follow_margin of the edge: the crossed stance cannot stop it
        # (a capture point just outside can hover there while the foot is up)
        if inside > gains.step.follow_margin:
            return
        new.follow_land = _landing_origin(gains, xi, omega, side, _Soles(p_WS, R_WS), gains.step.swing_time, False,
                                          robot=robot)
        new.follow_start, new.follow, new.follow_t = np.asarray(state.p_stance, float).copy(), 1, 0.0
        crossed = state.swing_side
        new.follow_back = follow_back_off(side, p_WS[side], R_WS[side], crossed, p_WS[crossed], R_WS[crossed],
                                          robot)
    elif state.follow == 1:
        new.follow_t = state.follow_t + dt
        touched = new.follow_t > 0.5 * gains.step.swing_time and fz > gains.contact_force
        if touched or new.follow_t >= gains.step.swing_time:
            crossed = state.p_land.copy()
            new.p_land = swing_position(follow_state(new), gains.step.swing_time, 0.0)
            new.p_land[2] = state.follow_land[2]
            new.side, new.p_start, new.p_stance = SIDE_INDEX[side], state.follow_start.copy(), crossed
            new.yaw_land = state.yaw_land[::-1].copy()
            new.crossover, new.follow, new.t = 0, 2, 0.0


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector (3, rad) of the rotation matrix ``R``: angle times unit axis."""
    angle_axis = RotationMatrix(np.asarray(R, float)).ToAngleAxis()
    return angle_axis.angle() * angle_axis.axis()


def rotation_matrix(v: np.ndarray) -> np.ndarray:
    """The rotation matrix (3x3) of the rotation vector ``v`` (rad)."""
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    return RotationMatrix(AngleAxis(angle, np.asarray(v, float) / angle)).matrix()


def soles_hull(p_WS: dict, R_WS: dict, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """The hull (counter-clockwise corners, m, W) of both soles at (``p_WS``, ``R_WS``),
    whether or not they carry weight."""
    return convex_hull(np.vstack([sole_polygon(s, p_WS[s], R_WS[s], robot) for s in SIDES]))


def rest_point(xi: np.ndarray, p_WS: dict, R_WS: dict, margin: float, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """Where the CoM comes to rest after touchdown (2, m, W): the capture point, kept
    ``margin`` m inside the hull of both soles (the linear inverted pendulum stops at
    its capture point when the ZMP stays there)."""
    hull = soles_hull(p_WS, R_WS, robot)
    p = np.asarray(xi, float)
    if distance_inside_polygon(p, hull) >= margin:
        return p.copy()
    centroid = hull.mean(axis=0)
    # along the line to the hull's centroid, to the first point ``margin`` inside
    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if distance_inside_polygon(p + mid * (centroid - p), hull) >= margin:
            hi = mid
        else:
            lo = mid
    return p + hi * (centroid - p)


def reach_down(state: CaptureStepState, side: str, z_measured: float, fz: float, contact_force: float,
               fraction: float) -> float:
    """How far (m) to lower ``side``'s commanded sole after touchdown (rule 4): ``fraction``
    of its measured height ``z_measured`` above ``state.ground`` if it carries less than
    ``contact_force`` (N), else 0."""
    if not landed(state) or fz >= contact_force:
        return 0.0
    return fraction * max(z_measured - float(state.ground[SIDE_INDEX[side]]), 0.0)


def smooth_reach(previous: float, target: float, dt: float, time_constant: float) -> float:
    """The lowering (m) of a sole this tick (rule 4): ``previous`` moved toward the
    :func:`reach_down` ``target`` with ``time_constant`` s (first order, ``dt`` s ticks).
    The target is 0 once the sole carries ``contact_force``; a sole touching down on its
    edge does so with its origin still mm up, and switched at once its command would jump
    by the full reach every other tick (the knee chattering at its 6 rad/s limit for 0.3 s)."""
    return previous + (target - previous) * min(dt / time_constant, 1.0)


def landing_yield(state: CaptureStepState, fraction: float, duration: float) -> float:
    """How far (a fraction in [0, 1)) the landing leg's joint commands are moved from their
    IK targets toward the measured joints this tick (rule 4, the impact): ``fraction``
    for ``duration`` s after the landing sole's first contact (``state.contact_t``), then
    linearly back to 0 over as long again; 0 before that contact (a swing that ends above
    the ground keeps reaching down at full stiffness), once a crossover's follow-up step
    has landed (``state.follow`` 2) and with ``fraction`` 0.

    The plant's PD then pulls the leg with ``1 - fraction`` of its stiffness toward where
    it already is, and with its full damping: the touchdown's impulse (2-4 kN for 10-20 ms
    after a push above the ankle's limit) bends the stiff leg by up to 0.1 rad, and without
    the yield its PD springs back, throwing the body up until neither sole carries it.

    A crossover's crossed leg yields on its first contact's tick (releasing its lag,
    :func:`yields_at_once`) and while the follow-up step swings (``state.follow`` 1: the
    crossed leg carries the body alone), not in between or without a follow-up step: in
    the crossed stance it must take the body back from over the stance foot (yielded for
    the whole ``duration``, LS 22 N s toward the support foot without a follow-up step
    falls)."""
    if fraction <= 0.0 or state.phase != LANDED or state.contact_t < 0.0:
        return 0.0
    if state.crossover:
        if state.follow != 1 and state.contact_t > 0.0:
            return 0.0
    elif state.follow:
        return 0.0
    if state.contact_t <= duration:
        return fraction
    return fraction * max(0.0, 1.0 - (state.contact_t - duration) / duration)


def yields_at_once(state: CaptureStepState) -> bool:
    """Whether the landing leg's yield (:func:`landing_yield`) acts after the joint rate
    limit (the stabilizer's law 6) rather than before it: for a crossover's crossed leg.
    Its swing keeps the line to the hip and ends with the sole up to 6 cm above the
    ground; the leg reaches down in the landed phase without a velocity feed-forward, its
    knee lagging its rate-limited command by 0.2 rad (kd / kp times 6 rad/s). At contact
    that lag is a loaded spring: released no faster than the rate limit, it throws the body
    off both feet (LS 28 N s toward the support foot: the CoM's vertical speed from -0.36
    to +0.35 m/s in 10 ms, 20 ms with no sole loaded). A step's landing leg, fed its
    command's rate through the swing, touches down with no such lag, and its yield, rate
    limited, softens the leg over a few ticks (at once, CS 89 N s forward falls)."""
    return bool(state.crossover)


def yielded(q_cmd: np.ndarray, q_measured: np.ndarray, fraction: float) -> np.ndarray:
    """``q_cmd`` moved ``fraction`` of the way to ``q_measured`` (:func:`landing_yield`)."""
    return q_cmd + fraction * (np.asarray(q_measured, float) - q_cmd)


def lowest_soles(previous: CaptureStepState, state: CaptureStepState, z_measured) -> np.ndarray:
    """``state.ground``: the lowest measured z (m) of each sole since the trigger (the
    measured z on the trigger's tick, then the running minimum)."""
    z = np.asarray(z_measured, float)
    if state.phase == IDLE:
        return np.zeros(2)
    return z.copy() if previous.phase == IDLE else np.minimum(previous.ground, z)


def landed(state: CaptureStepState) -> bool:
    """Whether the swing foot is down (landed or being re-anchored)."""
    return state.phase in (LANDED, REANCHOR)


def landed_correction(state: CaptureStepState, p_WB_cmd: np.ndarray, upright_time: float, rest_time: float,
                      settle_time: float, p_WS: dict, R_WS: dict, robot: RobotDescription = HUMANOID):
    """(R, p) of the map from W to the commanded waist's world after touchdown.

    At touchdown it is X_WB_cmd X_WB_meas^-1, so that no leg command jumps. Then its
    rotation (the body's tilt) decays with time constant ``upright_time`` s, which rights
    the body over both feet, and the waist is carried horizontally from where it landed

    * to above the CoM's rest point ``state.com_rest`` with ``rest_time`` (about 1 /
      omega: the path of a linear inverted pendulum to its capture point with the ZMP
      held there), and from there
    * to above its settle point (:func:`settle_point` of ``state.settle_fraction`` with the
      soles ``p_WS``, ``R_WS``) on a quintic blend that
      ends, at rest, ``settle_time`` s after touchdown (before the stance is handed
      over); this loads the other foot too

    ("above": plus ``state.waist_offset``, the waist's offset from the CoM). On the same
    quintic the waist comes down by ``state.crouch`` (:func:`crouch_for_reach`, bounded by
    :func:`crouch_within_ankle_range` so that no ankle stands at its pitch limit).
    """
    fast = math.exp(-state.t / rest_time)
    settle = 1.0 - _quintic(min(state.t / settle_time, 1.0))
    R = rotation_matrix(state.tilt_land * math.exp(-state.t / upright_time))
    rest, mid = _waist_path_ends(state, p_WS, R_WS, robot)
    anchor = state.p_waist_land.copy()
    anchor[:2] = mid + settle * (rest - mid) + fast * (state.p_waist_land[:2] - rest)
    anchor[2] -= (1.0 - settle) * state.crouch
    return R, np.asarray(p_WB_cmd) - R @ anchor


def _waist_path_ends(state: CaptureStepState, p_WS: dict, R_WS: dict, robot: RobotDescription):
    """(rest, mid) (2, m, W): the waist above the CoM's rest point and above its settle
    point (:func:`settle_point`), the two ends of its path after touchdown."""
    return (np.asarray(state.com_rest, float) + state.waist_offset,
            settle_point(state.com_rest, p_WS, R_WS, state.settle_fraction, robot) + state.waist_offset)


def settle_point(com_rest: np.ndarray, p_WS: dict, R_WS: dict, fraction: float,
                 robot: RobotDescription = HUMANOID) -> np.ndarray:
    """Where the CoM's path after touchdown ends (2, m, W): the point of the segment from
    the left to the right sole centre nearest ``com_rest``, kept ``fraction`` of the
    segment's length from either end (``step.settle_fraction``; after a crossover 0.5,
    after its follow-up step, rule 4b, ``follow_settle_fraction``); with ``fraction`` 0.5
    the middle of the two soles."""
    if fraction >= 0.5:
        return soles_midpoint(p_WS, R_WS, robot)
    c_l, c_r = (sole_centre(s, p_WS[s], R_WS[s], robot) for s in SIDES)
    d = c_r - c_l
    f = clamp((np.asarray(com_rest, float) - c_l) @ d / max(float(d @ d), 1e-12), fraction, 1.0 - fraction)
    return c_l + f * d


def crouch_for_reach(p_WS: dict, R_WS: dict, waist_height: float, *, reach: float = 0.95,
                     max_crouch: float = 0.12, robot: RobotDescription = HUMANOID, legs=None) -> float:
    """How far (m) to lower the waist, ``waist_height`` m above the soles, so that either
    leg reaches its sole with the waist above the *other* sole's centre, its hip-to-ankle
    distance at most ``reach`` of the leg's length: after a long step the operator may
    move the CoM onto either foot and lift the other (at most ``max_crouch``). ``legs``:
    the robot's leg solver (``systems/balance/leg_solver.py``: hip offsets, ankle height, leg
    length; default the closed form's, for a robot that has one)."""
    legs = make_leg_solver(None, robot) if legs is None else legs
    longest = reach * legs.leg_length
    need = 0.0
    for side, other in (("left", "right"), ("right", "left")):
        offset = legs.hip_offset(side)
        h = waist_height + float(offset[2]) - legs.ankle_height
        hip = sole_centre(other, p_WS[other], R_WS[other], robot) + R_WS[other][:2, :2] @ offset[:2]
        d = float(np.hypot(*(np.asarray(p_WS[side][:2]) - hip)))
        if d >= longest:
            return max_crouch
        need = max(need, h - math.sqrt(longest ** 2 - d ** 2))
    return min(max(need, 0.0), max_crouch)


def settle_fraction(state: CaptureStepState, gains) -> float:
    """The :func:`settle_point` fraction of a step landing now (``gains``: StabilizerGains):
    after a follow-up step ``follow_settle_fraction`` (rule 4b: near the foot the body
    stands on), after a crossover 0.5 (its narrow stance's middle), else
    ``step.settle_fraction``."""
    if state.follow == 2:
        return gains.step.follow_settle_fraction
    return 0.5 if state.crossover else gains.step.settle_fraction


def crouch_within_ankle_range(crouch: float, p_waist: np.ndarray, R_WB: np.ndarray, p_WS: dict, R_WS: dict,
                              ankle_pitch_range: dict, margin: float, *, resolution: float = 0.0025,
                              robot: RobotDescription = HUMANOID, legs=None) -> float:
    """``crouch`` (m), made smaller (in ``resolution`` m steps, down to 0) until, with the
    waist at ``p_waist`` lowered by it (``R_WB`` its orientation; m, W), each leg reaching
    its sole (``p_WS``, ``R_WS``) keeps its ankle pitch ``margin`` rad inside that leg's
    ``ankle_pitch_range`` (side -> (lower, upper), rad): a long split stance lowered for
    reach (:func:`crouch_for_reach`) bends the rear ankle to its dorsiflexion limit, and
    an ankle held at its limit has no torque left for the stabilizer's laws. ``legs``: the
    robot's leg solver (default the closed form's, for a robot that has one)."""
    legs = make_leg_solver(None, robot) if legs is None else legs
    pitch = robot.leg_index("ankle_pitch")
    c = float(crouch)
    while c > 0.0:
        p_B = np.asarray(p_waist, float) - np.array([0.0, 0.0, c])
        pitches = {s: legs.solve(s, p_B, R_WB, p_WS[s], R_WS[s])[pitch] for s in SIDES}
        if all(ankle_pitch_range[s][0] + margin <= pitches[s] <= ankle_pitch_range[s][1] - margin for s in SIDES):
            return c
        c = max(c - resolution, 0.0)
    return 0.0


def landed_acceleration(state: CaptureStepState, rest_time: float, settle_time: float,
                        p_WS: dict, R_WS: dict, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """The horizontal acceleration (2, m/s^2) of the waist's path of
    :func:`landed_correction` at ``state.t``: the CoM's planned acceleration, whose ZMP
    (c - c'' / omega^2) is the ZMP control's reference after touchdown. During the stop
    the path is the linear inverted pendulum's with its ZMP on the rest point, so that
    reference is the rest point itself."""
    t = state.t
    rest, mid = _waist_path_ends(state, p_WS, R_WS, robot)
    s = min(t / settle_time, 1.0)
    q2 = (60.0 * s - 180.0 * s * s + 120.0 * s ** 3) / settle_time ** 2 if s < 1.0 else 0.0
    fast2 = math.exp(-t / rest_time) / rest_time ** 2
    return -q2 * (rest - mid) + fast2 * (state.p_waist_land[:2] - rest)


def off_segment(p: np.ndarray, p_WS: dict, R_WS: dict, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """The offset (2, m) from ``p`` to the line through the two sole centres, across it."""
    c_l, c_r = (sole_centre(s, p_WS[s], R_WS[s], robot) for s in SIDES)
    u = (c_r - c_l) / max(float(np.hypot(*(c_r - c_l))), 1e-9)
    d = c_l - np.asarray(p, float)
    return d - float(d @ u) * u


def settle_duration(com_rest: np.ndarray, p_WS: dict, R_WS: dict, nominal: float, distance: float,
                    fraction: float = 0.5, robot: RobotDescription = HUMANOID) -> float:
    """How long (s) the waist's path from above the CoM's rest point ``com_rest`` to above
    its settle point (:func:`settle_point` with ``fraction``; 0.5: the middle of the soles)
    takes (:func:`landed_correction`): ``nominal`` s for a path of
    ``distance`` m, scaled by sqrt(D / distance) for a path of D m, the factor kept within
    ``SETTLE_SCALE``. The quintic's peak acceleration, 5.77 D / T^2, is then the same for
    every step: a short path (a crossover's narrow stance) is not dragged out, a long one
    (a long step) does not rock the ZMP off its planned path."""
    d = float(np.hypot(*(np.asarray(com_rest, float) - settle_point(com_rest, p_WS, R_WS, fraction, robot))))
    return nominal * min(max(math.sqrt(d / distance), SETTLE_SCALE[0]), SETTLE_SCALE[1])


#: The range of :func:`settle_duration`'s factor on the nominal settle time.
SETTLE_SCALE = (0.5, 1.5)


def soles_midpoint(p_WS: dict, R_WS: dict, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """The midpoint (2, m, W) of the two sole centres."""
    return 0.5 * (sole_centre("left", p_WS["left"], R_WS["left"], robot)
                  + sole_centre("right", p_WS["right"], R_WS["right"], robot))


def to_world(correction, p_cmd: np.ndarray) -> np.ndarray:
    """A point of the commanded waist's world (m) in W, through ``correction`` = (R, p)."""
    R, p = correction
    return R.T @ (np.asarray(p_cmd, float) - p)
