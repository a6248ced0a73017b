"""The stabilizer's control laws (plain numpy): section III-A's reflex controller.

After Yokoi et al. 2001 and Kajita et al. 2010 (the HRP-2 stabilizer; hrpsys-base's
Stabilizer and mc_rtc's LIPM stabilizer are the reference implementations). The robot
is position controlled: every law here changes the *reference poses* of the waist and
the soles, and the legs' analytic IK turns them into joint commands.

Notation: W world, B waist, S a sole frame; ``tau`` ground-reaction torque about the
sole origin in sole axes; ``f`` normal force (N). Every state variable is clamped.

Each law's gains are a section of :class:`StabilizerGains` (``inclination``, ``zmp``,
``foot``, ``force``, ``dcm``, ``joints``), switched by its ``enabled``; the formulas name
the fields.

1. Body inclination control (``inclination``), waist roll/pitch error e = theta - theta_ref
   (rad, from the IMU) and rate w (rad/s)::

       d(phi)/dt = -k * e - d * w - phi / T,   |phi| <= max_tilt

   phi (roll, pitch) rotates the commanded waist about its origin relative to the feet,
   so the support leg(s) carry the correction. Like law 2 it holds (leaks only) while the
   ZMP is within ``zmp_edge_margin`` of the support polygon's edge: the soles are tipping
   (``edge_freeze``; not in the paper).
2. ZMP control (``zmp``): with the measured ZMP p low-passed at ``filter`` rad/s
   (``filter_double`` in double support, whose wide polygon allows a faster return;
   in single support the faster filter lets the operator's foot motion, through the
   uncontrolled Lx, Ly, push the ZMP around), p_f, and the reference ZMP p_ref::

       d(dp)/dt = k * (p_ref - p_f) - dp / T,   |dp| <= max_offset

   dp (x, y) moves the waist, hence the CoM, relative to the feet: moving the CoM toward
   p_ref moves the static ZMP there. After a capture step's touchdown dp is held (neither
   integrated nor leaked) until the step's planned CoM path is at rest
   (``step.settle_time``, scaled by the path's length): that path brings the ZMP back,
   and integrating its transient (the ZMP at a toe while the CoM stops) winds dp up to
   its clamp, which then takes seconds to leak out. From then on law 2 removes what is
   left, e.g. on a slope the static offset of the new stance. (The ZMP's immediate
   response to a CoM acceleration has the opposite sign; the filter and a small k
   keep the loop well below the pendulum's frequency.)
3. Foot adjustment (``foot``), per foot in contact, ankle damping control of the roll
   and pitch torques tau toward their targets tau_d::

       d(a)/dt = (tau - tau_d) / D - a / T,   |a| <= max_ankle

   with ``D`` in double support and ``D_single`` in single support (a sole that
   yields at its edge there shrinks the only polygon the robot has).

   a (roll, pitch) rotates that sole's reference about its ankle: a sole pressed at its
   toe (tau_y < tau_y_d) turns toe-up until the torque is the target, so each sole
   lies flat on tilted ground. A free foot has tau_d = 0 and also yields in z::

       d(z)/dt = f / D_z - z / T_free      (soft touchdown: the foot gives way)

   and out of contact every offset returns to zero with T_free.
4. Force distribution (``force``, with ``foot``; double support): the
   reference ZMP splits the weight between the sole centres c_l, c_r by its position
   along the segment between them,
   alpha = clamp(<p_ref - c_l, c_r - c_l> / |c_r - c_l|^2, 0, 1),
   f_l_d = (1 - alpha) f_total, f_r_d = alpha f_total, each at least ``min_support_force``
   (a support sole is never lifted by this law); each sole's target CoP is its centre
   plus the common offset that makes the two CoPs add up to the *measured* ZMP (so the
   ankles flatten the soles and never move the total ZMP, which is law 2's job),
   giving tau_d. The difference f_l - f_r follows its target through the legs'
   lengths (Kajita's foot force difference control)::

       d(dz)/dt = k * ((f_l_d - f_r_d) - (f_l - f_r)) - dz / T,
       left sole z -= dz / 2, right sole z += dz / 2,      |dz| <= foot.max_z

   In single support the support sole's target CoP is its measured CoP kept
   ``edge_margin`` inside its edges: the ankle yields only when the sole would roll over.

   **DCM feedback after a capture step** (``dcm``; not in the paper, after
   Kajita 2010 and mc_rtc's DCM stabilizer): once a step's planned CoM path is at rest
   (law 2's hold is over), the two CoPs add up instead to the ZMP that drives the
   capture point xi = c + v / omega of the measured CoM back onto the static reference
   p_ref (:func:`dcm_zmp_target`)::

       p_d = p_ref + clip(k * (xi - p_ref), max_offset),  xi' = omega (xi - p_d)

   so that xi - p_ref decays at (k - 1) omega. Only while both soles carry more
   than ``contact_force`` and the ZMP is ``zmp_edge_margin`` inside the polygon (a sole
   rolling on an edge has no torque to give; winding its ankle up there throws the body
   over the other way). The ankles then damp the body's rocking from foot to foot,
   which the slow law 2 (``zmp.k`` = 1 / s through a 4 rad/s filter) alone lets ring for a
   second. The same after a push ridden out in double support (``dcm.push``, no step),
   against the reference ZMP p_ref: latched from the tick the capture point is
   ``dcm.push_on`` from it until a step starts, a foot is no support, or p_ref moves
   (the operator; :func:`dcm_push_active`).
5. Capture step (``step``, ``systems/stepping/step_config.py``, ``systems/stepping/capture_step.py``; not in the paper): when the
   capture point of the measured CoM leaves the support polygon by ``step.trigger``, or
   comes within ``step.early_margin`` of an edge that a step can reach beyond, a
   foot is put down where the linear inverted pendulum predicts it at the end of a
   ``step.swing_time`` swing; in single support, a capture point at the stance foot's outer
   side edge is caught by the free foot crossing in front of it (``step.crossover``). Laws
   1-4 cannot survive such a push: the ZMP cannot leave the polygon. The Stabilizer
   applies it (it owns the sole poses) and hands the new stance to the RMC generator and
   the supervisor ``step.reanchor_time`` s after touchdown.
6. Joint limits (``joints``; safety clamps after hrpsys-base's SoftErrorLimiter):
   every joint command stays within that joint's declared position limits and moves no
   faster than ``speed_fraction`` of its declared velocity limit (the model's
   ``<velocity>``, 6 rad/s), per tick::

       q_cmd = q_prev + clip(clip(q_ik, q_min, q_max) - q_prev, -f v_max dt, +f v_max dt)

   (:func:`limit_joints`). Teleoperation reaches neither limit; a capture step reaches
   both (``docs/design_notes.md``).

The sole polygons are the robot description's (``robot``, default the project's model).
"""
import functools
import math
from dataclasses import dataclass, field, fields

import numpy as np

from models.robot_description import HUMANOID, RobotDescription
from systems.balance.leg_ik import rot_x, rot_y
from systems.scalar import clamp, clip
from systems.stepping.step_config import CaptureStepConfig
from systems.zmp import convex_hull, depth_inside, hull_of_points, sole_centre, sole_corner_points, sole_polygon

SIDES = ("left", "right")



def _validate_positive(section, prefix: str) -> None:
    """Every number of the dataclass ``section`` must be positive and finite, or 0 if it
    is one of the section's ``OFF_AT_ZERO`` fields (a gain or clamp whose 0 switches its
    term off); switches, bools, are not checked. The message names ``prefix.<field>``."""
    off_at_zero = getattr(section, "OFF_AT_ZERO", ())
    for f in fields(section):
        value = getattr(section, f.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        if f.name in off_at_zero:
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{prefix}.{f.name}: {value!r} is not allowed; must be a positive number "
                                 "or 0 (its term off)")
        elif not (np.isfinite(value) and value > 0):
            raise ValueError(f"{prefix}.{f.name}: {value!r} is not allowed; must be a positive number")


@dataclass
class InclinationGains:
    """Law 1, body inclination control."""
    enabled: bool = True
    k: float = 4.0             # [1/s] inclination error -> waist correction rate (0: off)
    d: float = 0.3             # [-] inclination rate -> waist correction rate (0: off)
    T: float = 2.0             # [s] leak of the correction
    max_tilt: float = 0.15     # [rad] clamp of the waist correction phi (0: no correction)
    OFF_AT_ZERO = ("k", "d", "max_tilt")


@dataclass
class ZmpGains:
    """Law 2, ZMP control."""
    enabled: bool = True
    k: float = 1.0             # [1/s] ZMP error -> waist offset rate (0: off)
    filter: float = 2.5        # [rad/s] measured ZMP low-pass, single support (k * filter << g / z_c)
    filter_double: float = 4.0  # [rad/s] the same in double support (a wide polygon: a faster return)
    T: float = 10.0            # [s] leak of the waist offset dp
    max_offset: float = 0.05   # [m] clamp of the waist offset dp (0: no offset)
    OFF_AT_ZERO = ("k", "max_offset")


@dataclass
class FootGains:
    """Law 3, foot adjustment: ankle damping control, and a free foot's vertical yield."""
    enabled: bool = True
    D: float = 120.0           # [N m s/rad] ankle damping, double support
    D_single: float = 150.0    # [N m s/rad] ankle damping, single support
    T: float = 10.0            # [s] leak of the ankle offsets
    max_ankle: float = 0.2     # [rad] clamp of the ankle offsets (0: no ankle offsets)
    D_z: float = 3000.0        # [N s/m] free-foot vertical damping
    T_free: float = 0.3        # [s] return of a free foot's offsets
    max_z: float = 0.03        # [m] clamp of a free foot's yield z and of law 4's dz (0: neither)
    OFF_AT_ZERO = ("max_ankle", "max_z")


@dataclass
class ForceGains:
    """Law 4, force distribution: double-support CoP targets and the foot force difference
    (with ``foot.enabled``; off: each ankle complies toward zero torque)."""
    enabled: bool = True
    k: float = 1.0e-4          # [m/(N s)] foot force difference gain (0: off)
    T: float = 10.0            # [s] leak of the force difference offset dz
    min_support_force: float = 30.0  # [N] double support: least normal force targeted on each sole
    edge_margin: float = 0.02  # [m] how far inside its edges a sole's CoP is kept
    OFF_AT_ZERO = ("k", "min_support_force", "edge_margin")


@dataclass
class DcmFeedbackGains:
    """Law 4's DCM feedback (beyond the paper): the double-support CoPs drive the capture
    point xi onto the reference ZMP, p_d = p_ref + k (xi - p_ref)."""
    enabled: bool = True       # after a capture step, once its planned path is at rest
    k: float = 3.0             # [-] xi converges at (k - 1) omega
    max_offset: float = 0.05   # [m] |p_d - p_ref| at most this
    push: bool = True          # ... and after a push ridden out in double support (no step)
    push_on: float = 0.04      # [m] ... from when the capture point is this far from the reference ZMP
    OFF_AT_ZERO = ()           # k = 0 is not off: the CoPs would then hold the reference ZMP


@dataclass
class JointLimitGains:
    """Law 6 (beyond the paper): joint commands within the model's position and velocity limits."""
    enabled: bool = True
    speed_fraction: float = 1.0  # [-] joint commands move at most this fraction of each velocity limit
    OFF_AT_ZERO = ()


@dataclass
class StabilizerGains:
    """The stabilizer's configuration (the scenario's ``stabilizer`` section): one section
    per law, each with its switch (``enabled``), gains and clamps (units in brackets)."""
    enabled: bool = True           # False: no stabilizer in the diagram (RMC drives the PDs)
    inclination: InclinationGains = field(default_factory=InclinationGains)
    zmp: ZmpGains = field(default_factory=ZmpGains)
    foot: FootGains = field(default_factory=FootGains)
    force: ForceGains = field(default_factory=ForceGains)
    dcm: DcmFeedbackGains = field(default_factory=DcmFeedbackGains)
    joints: JointLimitGains = field(default_factory=JointLimitGains)
    edge_freeze: bool = True       # laws 1, 2, 4 integrate only with the ZMP zmp_edge_margin inside (beyond the paper)
    zmp_edge_margin: float = 0.015 # [m] ... this far inside the support polygon
    contact_force: float = 20.0    # [N] a foot below this is out of contact
    step: CaptureStepConfig = field(default_factory=CaptureStepConfig)  # the capture step (systems/stepping/step_config.py), beyond the paper

    def validate(self) -> None:
        """Raises ValueError naming the first field (``stabilizer.<section>.<field>``) out
        of its range."""
        _validate_positive(self, "stabilizer")
        for name in ("inclination", "zmp", "foot", "force", "dcm", "joints"):
            _validate_positive(getattr(self, name), f"stabilizer.{name}")
        self.step.validate()


@dataclass
class StabilizerState:
    """The laws' integrators (all zero at rest)."""
    phi: np.ndarray = field(default_factory=lambda: np.zeros(2))        # waist roll, pitch [rad]
    dp: np.ndarray = field(default_factory=lambda: np.zeros(2))         # waist x, y offset [m]
    zmp_f: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))  # filtered ZMP [m]
    ankle: dict = field(default_factory=lambda: {s: np.zeros(2) for s in SIDES})  # roll, pitch [rad]
    z: dict = field(default_factory=lambda: {s: 0.0 for s in SIDES})    # sole height offsets [m]
    dz: float = 0.0                                                      # force difference [m]

    def to_vector(self) -> np.ndarray:
        return np.concatenate((self.phi, self.dp, self.zmp_f, self.ankle["left"], self.ankle["right"],
                               (self.z["left"], self.z["right"], self.dz)))

    @staticmethod
    def from_vector(x: np.ndarray) -> "StabilizerState":  # noqa: D102
        return StabilizerState(phi=x[0:2].copy(), dp=x[2:4].copy(), zmp_f=x[4:6].copy(),
                               ankle={"left": x[6:8].copy(), "right": x[8:10].copy()},
                               z={"left": float(x[10]), "right": float(x[11])}, dz=float(x[12]))

    SIZE = 13
    PHI = slice(0, 2)  # phi's columns in to_vector


@dataclass
class StabilizerInputs:
    """One tick's measurements and references (W unless noted)."""
    zmp_ref: np.ndarray            # (2) m
    waist_rpy_ref: np.ndarray      # (3) rad
    support: dict                  # side -> bool
    wrench: dict                   # side -> (6) [torque; force] about the sole origin, W axes
    zmp: np.ndarray                # (2) m, NaN when unloaded
    waist_rpy: np.ndarray          # (3) rad
    waist_rate: np.ndarray         # (3) rad/s, W
    R_WS: dict                     # side -> (3x3) reference sole orientation
    p_WS: dict                     # side -> (3) reference sole origin
    hold_zmp: bool = False         # law 2 holds dp (after a capture step's touchdown, while
                                   # its planned CoM path does the ZMP control's work)
    zmp_target: object = None      # (2) m or None: in double support the soles' CoPs add up to this
                                   # (law 4's DCM feedback after a capture step or a push), else to the
                                   # measured ZMP


def _clip(x, limit):
    """``x`` clipped to [-``limit``, ``limit``], NaN kept (:func:`systems.scalar.clip`)."""
    return clip(x, -limit, limit)


def _finite(v) -> bool:
    """Whether every element of the short vector ``v`` is finite (np.all(np.isfinite(v)))."""
    return all(math.isfinite(x) for x in v)


def limit_joints(q_prev: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 max_rate: np.ndarray, dt: float) -> np.ndarray:
    """Law 6: ``q`` (rad) clipped to [``lower``, ``upper``] (rad), then rate limited
    (:func:`limit_rate`)."""
    return limit_rate(q_prev, clip(np.asarray(q, float), lower, upper), max_rate, dt)


def limit_rate(q_prev: np.ndarray, q: np.ndarray, max_rate: np.ndarray, dt: float) -> np.ndarray:
    """Law 6: ``q`` (rad) moved from ``q_prev`` by at most ``max_rate`` (rad/s, per joint
    or one for all) times ``dt`` (s) in each joint."""
    q_prev = np.asarray(q_prev, float)
    limit = np.asarray(max_rate, float) * dt
    return q_prev + clip(np.asarray(q, float) - q_prev, -limit, limit)


def support_hull(inp: StabilizerInputs, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """The support polygon (counter-clockwise corners, m, W): hull of ``robot``'s support soles."""
    sides = [s for s in SIDES if inp.support[s]]
    if not sides:
        return _support_hull((), robot)
    # the cache key: each support sole's plan-view pose, rounded (one round per kind)
    xy = np.concatenate([inp.p_WS[s][:2] for s in sides]).round(7).tolist()
    rot = np.concatenate([inp.R_WS[s][:2, :2].ravel() for s in sides]).round(9).tolist()
    return _support_hull(tuple((s, xy[2 * i], xy[2 * i + 1], *rot[4 * i:4 * i + 4]) for i, s in enumerate(sides)),
                         robot)


def support_margin(p_xy: np.ndarray, inp: StabilizerInputs, robot: RobotDescription = HUMANOID) -> float:
    """Signed distance (m) of ``p_xy`` inside the support polygon (hull of the support
    soles; -inf without one), on plain floats: it runs twice a tick on soles that move."""
    sides = [s for s in SIDES if inp.support[s]]
    if not sides:
        return -math.inf
    points = []
    for s in sides:
        x, y = inp.p_WS[s][:2].tolist()
        r00, r01, r10, r11 = inp.R_WS[s][:2, :2].ravel().tolist()
        points += [(x + r00 * cx + r01 * cy, y + r10 * cx + r11 * cy) for cx, cy in sole_corner_points(s, robot)]
    return depth_inside(p_xy, points if len(sides) == 1 else _hull_of(tuple(points)))


@functools.lru_cache(maxsize=16)
def _hull_of(points: tuple) -> tuple:
    """:func:`systems.zmp.hull_of_points` of these corners, cached: the laws and the step
    reflex ask for the same support soles' hull several times a tick."""
    return tuple(hull_of_points(points))


@functools.lru_cache(maxsize=64)
def _support_hull(soles: tuple, robot: RobotDescription) -> np.ndarray:
    """Hull of ``robot``'s soles (side, x, y, R[:2,:2] row-major): cached, since the support
    soles stand still for many ticks while the hull costs tens of microseconds in Python."""
    if not soles:
        return np.zeros((0, 2))
    corners = np.vstack([sole_polygon(sole[0], np.array(sole[1:3]), np.array(sole[3:]).reshape(2, 2), robot)
                         for sole in soles])
    return convex_hull(corners)


def clamp_into_sole(p_xy: np.ndarray, side: str, p_WS: np.ndarray, R_WS: np.ndarray,
                    robot: RobotDescription = HUMANOID) -> np.ndarray:
    """The point of ``robot``'s ``side`` sole polygon nearest to ``p_xy`` (m, W), and it in the sole frame."""
    local = _clamp_into_sole_local(p_xy, side, p_WS, R_WS, robot)
    return p_WS[:2] + R_WS[:2, :2] @ local, local


def _clamp_into_sole_local(p_xy: np.ndarray, side: str, p_WS: np.ndarray, R_WS: np.ndarray,
                           robot: RobotDescription) -> np.ndarray:
    """:func:`clamp_into_sole`'s point in the sole frame (2, m) alone."""
    local = R_WS[:2, :2].T @ (np.asarray(p_xy) - p_WS[:2])
    return np.array([clamp(local[0], *robot.sole_x), clamp(local[1], *robot.sole_y[side])])


def dcm_zmp_target(xi: np.ndarray, p_ref: np.ndarray, k_dcm: float, max_offset: float) -> np.ndarray:
    """Law 4's DCM feedback (2, m, W): the ZMP p_ref + k_dcm (xi - p_ref), its offset from
    ``p_ref`` clipped to ``max_offset`` m in norm, that drives the capture point ``xi``
    (m) back onto the static reference ``p_ref`` (m): xi' = omega (xi - p_d)."""
    p_ref = np.asarray(p_ref, float)
    offset = k_dcm * (np.asarray(xi, float) - p_ref)
    norm = float(np.hypot(*offset))
    if norm > max_offset:
        offset *= max_offset / norm
    return p_ref + offset


#: m/s: a reference ZMP moving faster than this is the operator's (law 4's push feedback stops)
REFERENCE_AT_REST = 0.05


def dcm_push_active(active: bool, xi: np.ndarray, p_ref: np.ndarray, p_ref_previous: np.ndarray, double: bool,
                    dt: float, on: float) -> bool:
    """Law 4's DCM feedback after a push ridden out in double support: whether it acts
    this tick. It starts when the capture point ``xi`` (m, W) is more than ``on`` m from
    the reference ZMP ``p_ref`` (m, W) and goes on (``active``: last tick's answer) while
    both feet are support (``double``) and ``p_ref`` stands still (it moved at most
    ``REFERENCE_AT_REST`` m/s since ``p_ref_previous``, ``dt`` s ago)."""
    moved = float(np.hypot(*(np.asarray(p_ref, float) - np.asarray(p_ref_previous, float))))
    if not double or moved > REFERENCE_AT_REST * dt:
        return False
    return bool(active) or float(np.hypot(*(np.asarray(xi, float) - np.asarray(p_ref, float)))) > on


def cop_targets(inp: StabilizerInputs, gains: "StabilizerGains", settled: bool = True,
                robot: RobotDescription = HUMANOID):
    """Target normal forces (N) and CoPs (sole frame, m) of both of ``robot``'s soles.

    Double support: the reference ZMP splits the weight along the segment between the
    sole centres (alpha); each sole's target CoP is its centre plus the common offset
    that makes the soles' CoPs add up to the *measured* ZMP, so that the ankles only
    even out the soles (flat contact) and never move the total ZMP, which is the ZMP
    control's job (after a capture step's settle or a push, to ``inp.zmp_target`` instead,
    the DCM feedback, while both soles are loaded and the ZMP is ``settled`` inside the
    polygon); kept ``force.edge_margin`` inside the sole's edges, so that a sole rocking
    on an edge is laid flat again. Single support: the support sole's target CoP is its measured CoP
    kept ``force.edge_margin`` inside the sole's edges (the ankle yields only when the sole
    is about to roll over an edge).
    """
    centres = {s: sole_centre(s, inp.p_WS[s], inp.R_WS[s], robot) for s in SIDES}
    fz = {s: max(float(inp.wrench[s][5]), 0.0) for s in SIDES}
    f_total = fz["left"] + fz["right"]
    cop_local, force = {}, {s: 0.0 for s in SIDES}
    p_ref = np.asarray(inp.zmp_ref, float)
    if inp.support["left"] and inp.support["right"]:
        seg = centres["right"] - centres["left"]
        alpha = clamp((p_ref - centres["left"]) @ seg / (seg @ seg), 0.0, 1.0)
        # A support sole keeps at least min_support_force: pressed, not lifted, by the
        # force control (below the supervisor's threshold, so the other foot may lift).
        f_min = min(gains.force.min_support_force, 0.5 * f_total)
        f_left = clamp((1.0 - alpha) * f_total, f_min, f_total - f_min)
        force = {"left": f_left, "right": f_total - f_left}
        zmp = np.asarray(inp.zmp, float)
        flat = settled and min(fz.values()) > gains.contact_force
        if inp.zmp_target is not None and flat:
            zmp = np.asarray(inp.zmp_target, float)
        if f_total > gains.contact_force and _finite(zmp):
            offset = zmp - (fz["left"] * centres["left"] + fz["right"] * centres["right"]) / f_total
        else:
            offset = np.zeros(2)
        for s in SIDES:
            cop = _clamp_into_sole_local(centres[s] + offset, s, inp.p_WS[s], inp.R_WS[s], robot)
            cop_local[s] = _inside_edges(cop, s, gains.force.edge_margin, robot)
    else:
        for s in SIDES:
            cop_local[s] = np.zeros(2)
            if inp.support[s]:
                force[s] = f_total
                if fz[s] > gains.contact_force:
                    tau_S = inp.R_WS[s].T @ np.asarray(inp.wrench[s][:3])
                    measured = np.array([-tau_S[1], tau_S[0]]) / fz[s]
                    cop_local[s] = _inside_edges(measured, s, gains.force.edge_margin, robot)
    return force, cop_local


def _inside_edges(cop_local: np.ndarray, side: str, margin: float, robot: RobotDescription) -> np.ndarray:
    """``cop_local`` (sole frame, m) kept ``margin`` inside the edges of ``robot``'s ``side`` sole."""
    x0, x1 = robot.sole_x
    y0, y1 = robot.sole_y[side]
    return np.array([clamp(cop_local[0], x0 + margin, x1 - margin), clamp(cop_local[1], y0 + margin, y1 - margin)])


def step(gains: StabilizerGains, state: StabilizerState, inp: StabilizerInputs, dt: float,
         robot: RobotDescription = HUMANOID) -> StabilizerState:
    """One tick of every law for ``robot``'s soles; returns the new state (the input state
    is not modified)."""
    new = StabilizerState.from_vector(state.to_vector())
    g = gains

    zmp_valid = _finite(inp.zmp)
    double = inp.support["left"] and inp.support["right"]
    # Anti-windup for laws 1, 2 and 4: a ZMP at the support polygon's edge means the soles
    # are tipping (a push); the errors then say nothing about a static offset, and
    # integrating them pumps the rocking instead of damping it.
    settled = zmp_valid and (not g.edge_freeze or support_margin(np.asarray(inp.zmp), inp, robot) > g.zmp_edge_margin)

    # 1. body inclination
    if g.inclination.enabled:
        e = np.asarray(inp.waist_rpy[:2]) - np.asarray(inp.waist_rpy_ref[:2])
        w = np.asarray(inp.waist_rate[:2])
        drive = (-g.inclination.k * e - g.inclination.d * w) if settled else np.zeros(2)
        new.phi = _clip(state.phi + dt * (drive - state.phi / g.inclination.T), g.inclination.max_tilt)
    else:
        new.phi = np.zeros(2)

    # 2. ZMP control
    if zmp_valid:
        if not _finite(state.zmp_f):
            new.zmp_f = np.asarray(inp.zmp, float).copy()
        else:
            a = 1.0 - np.exp(-(g.zmp.filter_double if double else g.zmp.filter) * dt)
            new.zmp_f = state.zmp_f + a * (np.asarray(inp.zmp) - state.zmp_f)
    if g.zmp.enabled and inp.hold_zmp:
        new.dp = state.dp.copy()
    elif g.zmp.enabled and zmp_valid:
        error = (np.asarray(inp.zmp_ref) - new.zmp_f) if settled else np.zeros(2)
        new.dp = _clip(state.dp + dt * (g.zmp.k * error - state.dp / g.zmp.T), g.zmp.max_offset)
    else:
        new.dp = state.dp * max(0.0, 1.0 - dt / g.zmp.T) if g.zmp.enabled else np.zeros(2)

    # 3. and 4. foot adjustment with force distribution
    fz = {s: float(inp.wrench[s][5]) for s in SIDES}
    force_d, cop_d = cop_targets(inp, g, settled, robot)
    for s in SIDES:
        in_contact = fz[s] > g.contact_force
        if g.foot.enabled and in_contact:
            tau_S = inp.R_WS[s].T @ np.asarray(inp.wrench[s][:3])
            f = fz[s]
            # target torque about the sole origin for a CoP at cop_d: tau_x = y f, tau_y = -x f
            targeted = inp.support[s] and (g.force.enabled or not double)
            tau_d = np.array([cop_d[s][1] * f, -cop_d[s][0] * f]) if targeted else np.zeros(2)
            rate = (tau_S[:2] - tau_d) / (g.foot.D if double else g.foot.D_single) - state.ankle[s] / g.foot.T
            new.ankle[s] = _clip(state.ankle[s] + dt * rate, g.foot.max_ankle)
        else:
            new.ankle[s] = state.ankle[s] * max(0.0, 1.0 - dt / g.foot.T_free)
        if g.foot.enabled and not inp.support[s]:
            # a free foot yields to the ground (soft touchdown)
            new.z[s] = clamp(state.z[s] + dt * (max(fz[s], 0.0) / g.foot.D_z - state.z[s] / g.foot.T_free),
                          0.0, g.foot.max_z)
        else:
            new.z[s] = state.z[s] * max(0.0, 1.0 - dt / g.foot.T_free)
    if g.foot.enabled and g.force.enabled and double:
        # held, like laws 1 and 2, while the soles tip over an edge of the support polygon
        error = ((force_d["left"] - force_d["right"]) - (fz["left"] - fz["right"])) if settled else 0.0
        new.dz = clamp(state.dz + dt * (g.force.k * error - state.dz / g.force.T),
                        -g.foot.max_z, g.foot.max_z)
    else:
        new.dz = state.dz * max(0.0, 1.0 - dt / g.foot.T_free)
    return new


@dataclass
class ReferencePoses:
    """The reference model at one tick's ``q_ref`` (the Stabilizer's ``reference_poses`` port, W)."""
    q: np.ndarray = field(default_factory=lambda: np.zeros(0))  # generalized positions, base quaternion normalized
    R_WB: np.ndarray = field(default_factory=lambda: np.eye(3))  # waist orientation
    p_WS: dict = field(default_factory=dict)                     # side -> sole origin (3, m)
    R_WS: dict = field(default_factory=dict)                     # side -> sole orientation (3x3)


@dataclass
class ModifiedPoses:
    """The laws' commanded waist and soles (W) of one tick (the Stabilizer's ``modified_poses`` port)."""
    p_B: np.ndarray = field(default_factory=lambda: np.zeros(3))  # waist origin (m)
    R_B: np.ndarray = field(default_factory=lambda: np.eye(3))    # waist orientation
    soles: dict = field(default_factory=dict)                      # side -> (origin (3) m, orientation (3x3))


def modified_poses(state: StabilizerState, p_WB, R_WB, p_WS: dict, R_WS: dict, ankle_height: float):
    """The commanded waist and sole poses: the references with every law's offset applied."""
    R_B = rot_x(state.phi[0]) @ rot_y(state.phi[1]) @ R_WB
    p_B = np.asarray(p_WB, float).copy()
    p_B[:2] += state.dp
    soles = {}
    for s in SIDES:
        R = R_WS[s] @ rot_x(state.ankle[s][0]) @ rot_y(state.ankle[s][1])
        p_ankle = p_WS[s] + R_WS[s][:, 2] * ankle_height
        z = state.z[s] + (-0.5 * state.dz if s == "left" else 0.5 * state.dz)
        soles[s] = (p_ankle - R[:, 2] * ankle_height + np.array([0.0, 0.0, z]), R)
    return p_B, R_B, soles
