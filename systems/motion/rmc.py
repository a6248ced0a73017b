"""Resolved Momentum Control (RMC): the paper's eqs. (1)-(5) on a reference model.

This module is the math of the RMC motion generator (``systems/motion/rmc_motion_generator.py``
is the thin LeafSystem around it). It works on a *reference* MultibodyPlant of its own
(continuous, ``time_step = 0``, the humanoid only) and never on the measured state.

Conventions:

* Generalized velocities of the floating base: ``v = [w_B; v_B; joint rates]``, the
  waist's angular velocity and its origin's translational velocity, both in W.
* Twists are 6-vectors in Drake's SpatialVelocity order ``[w; v]`` in W; momentum is
  ``h = [L; P]`` (Drake's SpatialMomentum order): L about the CoM (N m s), P (kg m/s).
* The 36-vector of target twists holds, in :data:`systems.operator.joystick.TARGETS` order,
  ``head, right_hand, left_hand, torso, right_foot, left_foot``, each ``[w; v]``.

The limbs (eq. 1)
    ``right_leg`` (r_hip_yaw..r_ankle_roll, end effector ``r_sole``), ``left_leg``
    (``l_sole``), ``right_arm`` (r_shoulder_pitch..r_wrist_pitch, ``r_hand``) and
    ``left_arm`` (``l_hand``): 6x6 Jacobians J_i of the end-effector twist in W with
    respect to the limb's joints. The head is a fifth, angular-only limb: neck_yaw and
    neck_pitch, with the 3x2 angular Jacobian of body ``head``; the head's linear
    command is ignored. The chest joints and the grippers are held (zero rate). The limbs'
    joints and frames are the robot description's (:func:`limbs_of`; the joints no limb
    drives, :func:`held_joints`, are held; for JVRC-1 that is its three-joint waist, its
    "chest" limb, held like the project's chest). The limbs may have any number of joints
    (below).

Eq. (2)
    ``theta_dot_i = J_i^# (V_i_ref - X_i V_B)`` where ``X_i`` shifts the base twist to
    the end effector, ``w_i = w_B``, ``v_i = v_B + w_B x (p_i - p_B)`` (these are the
    first six columns of Drake's end-effector Jacobian, which is where they are read).

    ``J^#`` is a *damped* inverse (Nakamura & Hanafusa 1986; Maciejewski 1988), computed
    from the SVD ``J = U diag(s) V^T`` as ``J^# = V diag(s / (s^2 + lambda^2)) U^T`` with
    ``lambda^2 = damping^2 (1 - (s_min / eps)^2)`` when ``s_min < eps`` and 0 otherwise.
    Away from singularities (``s_min >= eps``) it is the exact inverse, so eq. (2) is
    exact; near one (a stretched knee: ``s_min -> 0``) the joint rates stay below about
    ``1 / (2 damping)`` per unit of twist. ``damping`` (m) is the scenario's
    ``rmc.damping``, ``eps`` (m) is :attr:`ResolvedMomentumControl.singular_threshold`
    (default 0.02 m; at half-sitting the legs' smallest singular value is 0.095 m, the arms' 0.050 m). The
    singular values mix angular and linear rows: the small one of a stretched leg is
    a linear (m/rad) direction, so both are lengths. While damped, an end effector no
    longer follows its command exactly (a support foot may creep); the momentum
    equation stays exact, since eq. (3) uses the same ``J^#``. The head's 3x2 Jacobian
    has orthonormal columns (yaw and pitch axes), so its ``J^#`` is the least-squares
    inverse: the head's angular velocity along the two neck axes follows the command,
    the third component is whatever the base gives.

Limbs of any length
    The project's model (four six-joint limbs, a two-joint neck) is solved as above, the
    four 6x6 Jacobians in one stack. Any other robot (JVRC-1: seven-joint arms, a
    three-joint neck) is solved limb by limb, with the same ``lambda^2`` schedule on the
    limb's smallest singular value ``s_min`` (the smallest of its min(m, n) values; m = 6,
    or 3 for the head's angular task, n the limb's joints):

    * n = m: the square solve above (the exact inverse while ``s_min >= eps``);
    * n > m (a seven-joint arm on the hand's 6-D twist): the damped minimum-norm inverse
      ``J^# = J^T (J J^T + lambda^2 E_m)^-1``; undamped it is the pseudo-inverse, which
      meets the twist exactly with the smallest joint rates (|theta_dot|, the rad/s of
      every joint weighted alike); the arm's self-motion is left at zero;
    * n < m (a two-joint neck): the damped least-squares inverse
      ``J^# = (J^T J + lambda^2 E_n)^-1 J^T``.

    ``damping`` (``lambda``'s maximum) and ``eps`` are the same lengths (m) as above: the
    singular values of a 6-row Jacobian mix m/rad (linear rows) and 1 (angular rows), the
    small ones of a stretched leg or arm being linear; the head's are dimensionless
    (about 1 for orthogonal neck axes), so it is never damped in practice. A three-joint
    neck on the 3-D head rotation is square: its ``J^#`` is the inverse and the head
    follows all three components of its angular command.

Eq. (3), in Drake's ``[angular; linear]`` order
    with ``A_G`` the centroidal momentum matrix (6 x nv), ``A_B`` its base columns and
    ``A_i`` its limb columns::

        A_bar = A_B - sum_i A_i J_i^# X_i
        V_B   = (S A_bar)^+ S (h_ref - sum_i A_i J_i^# V_i_ref)
                + (E6 - (S A_bar)^+ (S A_bar)) V_B_ref

    ``S`` selects the rows of ``h`` named in ``selection`` (default Px Py Pz Lz, the
    paper's ``S = [e1 e2 e3 e6]`` in its [P; L] order), ``V_B_ref`` is the ``torso``
    target twist (the null-space term). ``(S A_bar)^+`` is computed as
    ``(S A_bar)^T ((S A_bar)(S A_bar)^T)^-1`` (``S A_bar`` has full row rank), in the
    equivalent form ``V_B = V_B_ref + (S A_bar)^+ (b - S A_bar V_B_ref)``.

Eq. (5)
    ``P_ref = m k (r_ref - r_c)``, ``r_c`` the reference model's CoM; ``L_ref`` from the
    configuration.

Commands
    A support foot gets ``V_i_ref = 0`` whatever the command; an end effector that is not
    driven has a zero twist in the 36-vector and so holds its world pose (the paper).

Centroidal momentum matrix
    Drake has none (issue 16307). Because the base velocities are the waist's ``[w; v]``
    in W, the first six rows of the mass matrix map ``v`` to the spatial momentum about
    the waist origin ``Bo`` in W: ``[L_Bo; P] = M[0:6] v``; shifting to the CoM,
    ``L_G = L_Bo + (p_Bo - p_G) x P``. See :meth:`ResolvedMomentumControl.centroidal_momentum_matrix`.

Joint limits (``limit_joints``, default on)
    Write eq. (2) as ``v = T V_B + u``. T (nv x 6) has E6 in the base rows and
    ``-J_i^# X_i`` in limb i's rows; u has ``J_i^# V_i_ref`` there (held joints: zero
    rows). For fixed ``q`` the solve is linear in the target twists. It splits into
    ``v = v_0 + sum_t v_t``: ``v_0 = T K S h_ref`` is the momentum term alone (all twists
    zero), and ``v_t`` is target t's part. For the four full limbs and the head,
    ``v_t = u_t - T K S A_G u_t``, with ``u_t`` that limb's ``J_i^# V_i_ref`` rows; for
    the torso, ``v_t = T (E6 - K S A_bar) V_B_ref``. Here ``K = W^-1 (S A_bar)^T
    (S A_bar W^-1 (S A_bar)^T)^-1`` (6 x |S|) is eq. (3)'s weighted inverse. Each part
    keeps ``S A_G v_t = 0`` and ``S A_G v_0 = S h_ref``.

    Each actuated joint j has a rate window ``[lo_j, hi_j]`` (rad/s)::

        hi_j =  vmax_j clamp((q_upper_j - margin - q_j) / band, 0, 1)
        lo_j = -vmax_j clamp((q_j - q_lower_j - margin) / band, 0, 1)

    with ``vmax_j = joint_speed_fraction * (the plant's velocity limit)`` (rad/s),
    ``margin = joint_margin`` (rad) and ``band = joint_band`` (rad). The joint may move
    at full speed until it is ``band`` from the wall at ``margin`` inside the limit.
    Inside the band its speed toward the wall is at most proportional to the distance
    left, so it is zero at the wall. The window always contains 0, and a joint past a
    wall may always move back inward. An explicit step of ``dt`` at the bound leaves
    ``(1 - dt vmax / band)`` of the distance, so it never crosses the wall while
    ``dt < band / vmax`` (25 ms with the defaults and 6 rad/s).

    If ``v`` leaves a window, each target's twist is scaled by ``alpha_t`` in [0, 1].
    Take a set of joints, starting with those the full command takes out of their
    windows. For each joint j in it, ``alpha_j = clamp((hi_j - v_0j) / sum_{t: v_tj > 0}
    v_tj, 0, 1)`` (mirrored with ``lo_j`` and the negative parts). Then ``alpha_t =
    min alpha_j`` over the set's joints that t pushes outward. Any joint that
    ``v_0 + sum_t alpha_t v_t`` then takes out of its window joins the set, and the
    scales are computed again (the set only grows, so this ends). The bound is
    conservative: a joint in the set stays inside its window whatever the other
    targets' scales, provided ``v_0`` alone is inside it. The solution is
    ``v = v_0 + sum_t alpha_t v_t`` and ``h = A_G v``. Eq. (2) therefore holds for the
    scaled twists ``alpha_t V_t_ref``, and eq. (3)'s selected momentum equals
    ``S h_ref``. The idle_hands ``ride`` rule still reads the unscaled command.
    If ``v_0`` alone leaves a window (the momentum term drives a joint into its limit),
    the scaling cannot help there. The clamp in the integration below is the last
    resort, and it is reported.

Integration (:meth:`ResolvedMomentumControl.step`)
    one explicit step ``dt``: joints ``+= theta_dot dt``, base position ``+= v_B dt``,
    base orientation ``R <- exp([w_B dt]x) R`` (on the quaternion, normalized). Joint
    positions are clamped to the model's limits; the clamped joints are reported.
    A clamped step does not realize the solved joint rate for that joint, so the
    momentum equality (and the end-effector twist of that limb) is broken for that tick;
    the realized rates ``(q_next - q) / dt`` and their momentum are reported beside the
    solved ones.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from models.robot_description import HUMANOID, RobotDescription
from systems.operator.joystick import TARGETS
from systems.scalar import any_nonzero, clip

#: Momentum component names (same set as the scenario's ``rmc.selection``).
MOMENTUM_COMPONENTS: tuple[str, ...] = ("Px", "Py", "Pz", "Lx", "Ly", "Lz")
#: Row of each component in Drake's order h = [L; P].
MOMENTUM_ROW: dict[str, int] = {"Lx": 0, "Ly": 1, "Lz": 2, "Px": 3, "Py": 4, "Pz": 5}
DEFAULT_SELECTION: tuple[str, ...] = ("Px", "Py", "Pz", "Lz")
GRAVITY = 9.81  # m/s^2


@dataclass(frozen=True)
class Limb:
    """One of eq. (1)'s joint sets: ``target`` (a TARGETS name) is driven through ``joints``
    at the origin of ``frame`` (a frame name; a body's frame has the body's name)."""
    name: str
    target: str
    frame: str
    joints: tuple[str, ...]
    angular_only: bool = False


def limbs_of(robot: RobotDescription) -> tuple[Limb, ...]:
    """The limbs eq. (2) solves, from ``robot``'s chains and frames: the legs, the arms (in
    that order, the four full limbs) and the head (angular only)."""
    return (
        Limb("right_leg", "right_foot", robot.sole_frames["right"], tuple(robot.limbs["right_leg"])),
        Limb("left_leg", "left_foot", robot.sole_frames["left"], tuple(robot.limbs["left_leg"])),
        Limb("right_arm", "right_hand", robot.hand_frames["right"], tuple(robot.limbs["right_arm"])),
        Limb("left_arm", "left_hand", robot.hand_frames["left"], tuple(robot.limbs["left_arm"])),
        Limb("head", "head", robot.head_frame, tuple(robot.limbs["neck"]), angular_only=True),
    )


def held_joints(robot: RobotDescription) -> tuple[str, ...]:
    """The joints of ``robot`` that no limb of :func:`limbs_of` drives (in the plant's order):
    RMC holds them at zero rate."""
    driven = {j for limb in limbs_of(robot) for j in limb.joints}
    return tuple(j for j in robot.joint_names if j not in driven)


_NUM_FULL = 4  # the four full (6-D task) limbs come first in limbs_of's
_HEAD_JOINTS = 2


def unsupported_structure(robot: RobotDescription) -> str:
    """Why the solve cannot run ``robot`` ("" if it can). Limbs of any length are solved
    (module docstring, "Limbs of any length"); a limb needs at least one joint."""
    empty = [l.name for l in limbs_of(robot) if not l.joints]
    if not empty:
        return ""
    return f"{robot.name}: the RMC solve needs a joint in every limb; none in " + ", ".join(empty)


#: The project's model's limbs, their names and its held joints.
LIMBS: tuple[Limb, ...] = limbs_of(HUMANOID)
LIMB_NAMES: tuple[str, ...] = tuple(limb.name for limb in LIMBS)
HELD_JOINTS: tuple[str, ...] = held_joints(HUMANOID)
IDLE_HANDS = ("hold", "ride")

_TWIST_OFFSET = {name: 6 * k for k, name in enumerate(TARGETS)}
#: A target's part of a joint rate below this (rad/s) does not count as pushing it.
_PUSH_TOL = 1e-12
#: A joint rate beyond its window by less than this (rad/s) counts as inside.
_RATE_TOL = 1e-12


def selection_rows(selection) -> np.ndarray:
    """Row indices in h = [L; P] of the momentum components named in ``selection``.

    Raises ValueError naming ``selection`` when a name is unknown, repeated, or none given.
    """
    if isinstance(selection, str):
        raise ValueError(f"selection: expected a list of names among {', '.join(MOMENTUM_COMPONENTS)}, "
                         f"got the string {selection!r}")
    names = list(selection)
    bad = [s for s in names if s not in MOMENTUM_ROW]
    if bad or not names or len(set(names)) != len(names):
        raise ValueError(f"selection: {names!r} is not allowed; must be distinct names among "
                         f"{', '.join(MOMENTUM_COMPONENTS)}" + (f" (unknown: {bad})" if bad else ""))
    return np.array(sorted(MOMENTUM_ROW[s] for s in names), dtype=int)


def _is_real(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) \
        and math.isfinite(float(x))


def _vector(value, size: int, name: str) -> np.ndarray:
    x = np.asarray(value, dtype=float).reshape(-1) if np.ndim(value) <= 1 else None
    if x is None or x.shape != (size,):
        raise ValueError(f"{name}: expected a vector of {size} values, got shape {np.shape(value)}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: expected finite values, got {x}")
    return x


def quaternion_step(quat_wxyz: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
    """The unit quaternion of ``exp([w dt]x) R(quat)``, w the angular velocity in W."""
    qw, qx, qy, qz = np.asarray(quat_wxyz, float).tolist()
    wx, wy, wz = float(w[0]) * dt, float(w[1]) * dt, float(w[2]) * dt
    angle = math.sqrt(wx * wx + wy * wy + wz * wz)
    if angle > 1e-12:
        s = math.sin(0.5 * angle) / angle
        dw, dx, dy, dz = math.cos(0.5 * angle), wx * s, wy * s, wz * s
    else:
        dw, dx, dy, dz = 1.0, 0.5 * wx, 0.5 * wy, 0.5 * wz
    # Hamilton product d * q (world-frame increment on the left).
    rw = dw * qw - dx * qx - dy * qy - dz * qz
    rx = dw * qx + dx * qw + dy * qz - dz * qy
    ry = dw * qy - dx * qz + dy * qw + dz * qx
    rz = dw * qz + dx * qy - dy * qx + dz * qw
    n = math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
    return np.array([rw / n, rx / n, ry / n, rz / n])


@dataclass
class RmcSolution:
    """One RMC solve at configuration ``q`` (all vectors in W, SI units).

    ``v`` (nv): generalized velocities [w_B; v_B; joint rates] solved by eqs. (2)-(3);
    ``V_B`` (6): base twist [w_B; v_B]; ``theta_dot``: joint rates per limb name;
    ``h_ref`` (6): [L_ref; P_ref] (eq. 5); ``h`` (6): [L; P] = A_G v achieved on the
    reference model; ``selected_rows``: rows of h that S selects; ``com`` (3, m): CoM of
    the reference model at ``q``; ``mass`` (kg); ``V_ref``: the end-effector twists used
    per limb (support feet zeroed; the head's is angular, 3); ``sigma_min`` (5): the
    smallest singular value per limb; ``damping_sq`` (5): lambda^2 per limb (0: exact).
    Joint limits (module docstring): ``twist_scale`` (target name -> alpha_t in [0, 1],
    1 = unscaled), ``limiting_joint`` (target name -> the ``joint_names`` name of the joint
    that set alpha_t, "" if none); ``V_ref`` holds the scaled twists; ``rate_lower``,
    ``rate_upper`` (one per joint, rad/s): the rate windows (None with ``limit_joints``
    off). ``joint_names``: the robot's joints, in the plant's order. Filled by
    :meth:`ResolvedMomentumControl.step` only: ``at_limit`` (a bool per joint, in
    ``joint_names`` order: at a position limit after the step), ``v_realized`` (nv,
    (q_next - q) / dt for the joints) and ``h_realized`` (6, A_G v_realized).
    """
    v: np.ndarray
    V_B: np.ndarray
    theta_dot: dict
    h_ref: np.ndarray
    h: np.ndarray
    selected_rows: np.ndarray
    com: np.ndarray
    mass: float
    V_ref: dict
    sigma_min: np.ndarray
    damping_sq: np.ndarray
    A_G: np.ndarray
    twist_scale: dict = field(default_factory=lambda: dict.fromkeys(TARGETS, 1.0))
    limiting_joint: dict = field(default_factory=lambda: dict.fromkeys(TARGETS, ""))
    rate_lower: np.ndarray | None = None
    rate_upper: np.ndarray | None = None
    joint_names: tuple = ()
    at_limit: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    v_realized: np.ndarray | None = None
    h_realized: np.ndarray | None = None

    @property
    def clamped_joints(self) -> tuple[str, ...]:
        """Names of the joints at a position limit after the step."""
        return tuple(n for n, a in zip(self.joint_names, self.at_limit) if a)


class ResolvedMomentumControl:
    """RMC on a reference humanoid model: eqs. (2), (3) and (5); see the module docstring.

    ``plant``: a finalized, continuous MultibodyPlant holding ``robot`` only (a robot
    description, default the project's model: its floating base body first in v, its
    joints in ``robot.joint_names`` order after it). ``k`` (1/s): eq. (5)'s
    gain; ``selection``: momentum components among Px Py Pz Lx Ly Lz; ``L_ref`` (3,
    N m s); ``damping`` (m): the damped inverse's maximal damping; ``singular_threshold``
    (m): the smallest singular value below which damping starts. Joint limits
    (module docstring): ``limit_joints`` (False: the paper's method alone, with only
    the clamp after the step), ``joint_margin`` (rad, the wall's distance inside each
    position limit), ``joint_band`` (rad, the distance before the wall over which the
    speed toward it falls to zero) and ``joint_speed_fraction`` (the fraction of the
    plant's velocity limits allowed). Use :meth:`from_config` for an object with fields
    k, selection, L_ref, damping (and optionally the others).
    """

    def __init__(self, plant: MultibodyPlant, *, k: float = 10.0, selection=DEFAULT_SELECTION,
                 L_ref=(0.0, 0.0, 0.0), damping: float = 0.01, singular_threshold: float = 0.02,
                 rotation_weight: float = 10.0, idle_hands: str = "hold", limit_joints: bool = True,
                 joint_margin: float = 0.05, joint_band: float = 0.15, joint_speed_fraction: float = 1.0,
                 robot: RobotDescription = HUMANOID):
        why = unsupported_structure(robot)
        if why:
            raise ValueError(f"robot: {why}")
        if not plant.is_finalized():
            raise ValueError("plant: must be finalized")
        if plant.time_step() != 0.0:
            raise ValueError(f"plant: the reference model must be continuous (time_step 0), "
                             f"got {plant.time_step()}")
        if not (isinstance(k, (int, float)) and math.isfinite(k) and k > 0):
            raise ValueError(f"k: must be a positive gain in 1/s, got {k!r}")
        if not (math.isfinite(damping) and damping >= 0):
            raise ValueError(f"damping: must be a non-negative length in m, got {damping!r}")
        if not (math.isfinite(singular_threshold) and singular_threshold > 0):
            raise ValueError(f"singular_threshold: must be a positive length in m, got {singular_threshold!r}")
        if not (math.isfinite(rotation_weight) and rotation_weight > 0):
            raise ValueError(f"rotation_weight: must be a positive weight in m^2, got {rotation_weight!r}")
        if idle_hands not in IDLE_HANDS:
            raise ValueError(f"idle_hands: {idle_hands!r} is not one of {', '.join(IDLE_HANDS)}")
        if not isinstance(limit_joints, (bool, np.bool_)):
            raise ValueError(f"limit_joints: must be True or False, got {limit_joints!r}")
        if not (_is_real(joint_margin) and 0.0 <= joint_margin < math.inf):
            raise ValueError(f"joint_margin: must be a finite angle >= 0 rad, got {joint_margin!r}")
        if not (_is_real(joint_band) and 0.0 < joint_band < math.inf):
            raise ValueError(f"joint_band: must be a finite angle > 0 rad, got {joint_band!r}")
        if not (_is_real(joint_speed_fraction) and 0.0 < joint_speed_fraction <= 1.0):
            raise ValueError(f"joint_speed_fraction: must be in (0, 1], got {joint_speed_fraction!r}")
        # "hold": a hand without a command keeps its pose in W (the paper's zero target
        # velocity); "ride": its arm joints are held instead, so it moves with the chest.
        self.idle_hands = idle_hands
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        # Eq. (3)'s generalized inverse is weighted: min (w |omega_B|^2 + |v_B|^2), so that
        # the momentum is made by translating the waist rather than by tilting it
        # (the plain pseudo-inverse compares rad/s with m/s one to one).
        self.rotation_weight = float(rotation_weight)
        self._W_inv = np.r_[np.full(3, 1.0 / rotation_weight), np.ones(3)]
        self.k = float(k)
        self.selected_rows = selection_rows(selection)
        self.selection = tuple(selection)
        self.L_ref = _vector(L_ref, 3, "L_ref")
        self.damping = float(damping)
        self.singular_threshold = float(singular_threshold)
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        self.robot = robot
        self.limbs = limbs_of(robot)
        #: the robot's joints, in the plant's order after the floating base
        self.joint_names: tuple[str, ...] = tuple(robot.joint_names)
        joint_names = self.joint_names

        base = plant.GetBodyByName(robot.base_body)
        if not base.is_floating_base_body() or base.floating_velocities_start_in_v() != 0 \
                or base.floating_positions_start() != 0:
            raise ValueError(f"plant: body {robot.base_body!r} must be the floating base, first in q and v")
        joint_v = np.array([plant.GetJointByName(n).velocity_start() for n in joint_names])
        joint_q = np.array([plant.GetJointByName(n).position_start() for n in joint_names])
        if not (np.array_equal(joint_v, 6 + np.arange(len(joint_names)))
                and np.array_equal(joint_q, 7 + np.arange(len(joint_names)))):
            raise ValueError(f"plant: joints must be in {robot.name}'s joint order after the floating base")
        self._frames = [plant.GetFrameByName(l.frame) for l in self.limbs]
        self._world = plant.world_frame()
        self._cols = [np.array([plant.GetJointByName(n).velocity_start() for n in l.joints]) for l in self.limbs]
        # The stacked solve (four six-joint limbs, a two-joint neck: the project's model)
        # or the per-limb one (any other lengths; module docstring, "Limbs of any length").
        self._stacked = (all(len(c) == 6 for c in self._cols[:_NUM_FULL])
                         and len(self._cols[_NUM_FULL]) == _HEAD_JOINTS)
        self._head_cols = self._cols[_NUM_FULL]
        if self._stacked:
            # Columns of the 6-DOF limbs, stacked: (4, 6).
            self._full_cols = np.array(self._cols[:_NUM_FULL])
            # Fancy indices picking J_i = J_full[i][:, cols_i] out of the (4, 6, nv) stack.
            self._I0 = np.arange(_NUM_FULL)[:, None, None]
            self._I1 = np.arange(6)[None, :, None]
            self._I2 = self._full_cols[:, None, :]
        else:
            self._full_cols = list(self._cols[:_NUM_FULL])
        self._twist_index = np.array([np.arange(6) + _TWIST_OFFSET[l.target] for l in self.limbs[:_NUM_FULL]])
        self._head_twist = np.arange(3) + _TWIST_OFFSET["head"]
        self._torso_twist = np.arange(6) + _TWIST_OFFSET["torso"]
        self._limb_rows = (self._full_cols.reshape(-1) if self._stacked
                           else np.concatenate(self._full_cols))
        self._T = np.zeros((self.nv, 6))
        self._T[:6] = np.eye(6)
        self._u = np.zeros(self.nv)
        self.q_lower = plant.GetPositionLowerLimits()[7:].copy()
        self.q_upper = plant.GetPositionUpperLimits()[7:].copy()
        self._zero3 = np.zeros(3)
        self._skew = np.zeros((3, 3))
        self._base_frame = base.body_frame()
        self._eye6 = np.eye(6)
        # Joint limits: the walls at joint_margin inside the limits and the rate windows'
        # slope vmax / band (rad/s per rad).
        self.limit_joints = bool(limit_joints)
        self.joint_margin = float(joint_margin)
        self.joint_band = float(joint_band)
        self.joint_speed_fraction = float(joint_speed_fraction)
        v_lim = np.minimum(plant.GetVelocityUpperLimits()[6:], -plant.GetVelocityLowerLimits()[6:])
        if self.limit_joints and not np.all(np.isfinite(v_lim) & (v_lim > 0)):
            raise ValueError("plant: limit_joints needs finite positive joint velocity limits, got "
                             f"{dict(zip(joint_names, v_lim))}")
        self.vmax = self.joint_speed_fraction * v_lim
        self._wall_upper = self.q_upper - self.joint_margin
        self._wall_lower = self.q_lower + self.joint_margin
        self._slope = self.vmax / self.joint_band
        self._sign2 = np.array([[1.0], [-1.0]])
        self._slope2 = self._sign2 * self._slope
        self._slope_walls2 = self._slope * np.array([self._wall_upper, -self._wall_lower])
        # Column (TARGETS index) of each limb's target, and the torso's.
        self._limb_target = np.array([TARGETS.index(l.target) for l in self.limbs[:_NUM_FULL]])
        self._head_target = TARGETS.index("head")
        self._torso_target = TARGETS.index("torso")
        n_u = len(TARGETS) + 1
        r0, r1 = int(self.selected_rows[0]), int(self.selected_rows[-1]) + 1
        self._rows_index = slice(r0, r1) if r1 - r0 == len(self.selected_rows) else self.selected_rows
        self._U = np.zeros((self.nv, n_u))
        if self._stacked:
            self._U_limb_index = (self._full_cols * n_u + self._limb_target[:, None]).reshape(-1)
        else:
            self._U_limb_index = np.concatenate([c * n_u + t for c, t in zip(self._full_cols, self._limb_target)])
        self._U_head_index = self._head_cols * n_u + self._head_target

    @classmethod
    def from_config(cls, plant: MultibodyPlant, config, **kwargs) -> "ResolvedMomentumControl":
        """From an object with fields ``k``, ``selection``, ``L_ref``, ``damping`` (e.g. RmcConfig);
        its fields rotation_weight, idle_hands, limit_joints, joint_margin, joint_band and
        joint_speed_fraction are used when present (``kwargs`` take precedence)."""
        for name in ("k", "selection", "L_ref", "damping"):
            if not hasattr(config, name):
                raise ValueError(f"config: has no field {name!r}; needs k, selection, L_ref, damping")
        for name in ("rotation_weight", "idle_hands", "limit_joints", "joint_margin", "joint_band",
                     "joint_speed_fraction"):
            if hasattr(config, name):
                kwargs.setdefault(name, getattr(config, name))
        return cls(plant, k=config.k, selection=config.selection, L_ref=config.L_ref,
                   damping=config.damping, **kwargs)

    # ------------------------------------------------------------ properties

    @property
    def plant(self) -> MultibodyPlant:
        return self._plant

    @property
    def context(self):
        """The reference model's own context (holds the last ``q`` solved at)."""
        return self._context

    # ------------------------------------------------------------ kinematics

    def set_positions(self, q) -> None:
        self._plant.SetPositions(self._context, q)

    def centroidal_momentum_matrix(self, q=None) -> tuple[np.ndarray, np.ndarray, float]:
        """``(A_G, p_WG, m)``: A_G (6 x nv) with ``[L_G; P] = A_G v``, the CoM and the mass.

        From the mass matrix: its first six rows give ``[L_Bo; P]`` about the base origin
        Bo (the base velocities being [w; v_Bo] in W); ``L_G = L_Bo + (p_Bo - p_G) x P``.
        """
        plant, ctx = self._plant, self._context
        if q is not None:
            plant.SetPositions(ctx, q)
        M = plant.CalcMassMatrix(ctx)
        m = float(M[3, 3])
        # M[0:3, 3:6] = m [p_G - p_Bo]x (the coupling of L_Bo with v_Bo): the CoM offset.
        cx, cy, cz = float(M[2, 4]) / m, float(M[0, 5]) / m, float(M[1, 3]) / m
        p_Bo = self._base_frame.CalcPoseInWorld(ctx).translation() if q is None else q[4:7]
        p_G = np.array([p_Bo[0] + cx, p_Bo[1] + cy, p_Bo[2] + cz])
        # A[0:3] = M[0:3] + [p_Bo - p_G]x M[3:6] (tiny numpy ops are slow: one matmul).
        S = self._skew
        S[0, 1], S[0, 2], S[1, 0], S[1, 2], S[2, 0], S[2, 1] = cz, -cy, -cz, cx, cy, -cx
        A = M[:6].copy()
        A[:3] += S @ M[3:6]
        return A, p_G, m

    def damped_inverse(self, J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J^#, s_min, lambda^2)`` for a stack (n, 6, 6) of Jacobians (general, by SVD).

        ``J^# = V diag(s / (s^2 + lambda^2)) U^T = J^T (J J^T + lambda^2 E)^-1``.
        """
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        s_min = s[..., -1]
        lam2 = self._lambda_sq(s_min)
        gain = s / np.maximum(s * s + lam2[..., None], 1e-300)   # s = 0 (undamped): gain 0
        Jinv = np.matmul(np.swapaxes(Vt, -1, -2) * gain[..., None, :], np.swapaxes(U, -1, -2))
        return Jinv, s_min, lam2

    def _lambda_sq(self, s_min: np.ndarray) -> np.ndarray:
        eps = self.singular_threshold
        if float(s_min.min()) >= eps:
            return np.zeros(s_min.shape)
        return np.where(s_min < eps, self.damping ** 2 * (1.0 - (s_min / eps) ** 2), 0.0)

    def _damped_inverse_fast(self, J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`damped_inverse` for the (4, 6, 6) limb stack, cheaper in the usual case.

        ``s_min^2`` is the smallest eigenvalue of ``J J^T``; undamped limbs (all of them,
        away from singularities) get the exact inverse ``inv(J)``.
        """
        G = np.matmul(J, np.swapaxes(J, 1, 2))
        ev = np.linalg.eigvalsh(G)[:, 0]
        s_min = np.sqrt(np.maximum(ev, 0.0))
        lam2 = self._lambda_sq(s_min)
        try:
            if not any_nonzero(lam2):
                return np.linalg.inv(J), s_min, lam2
            Jinv = np.matmul(np.swapaxes(J, 1, 2), np.linalg.inv(G + lam2[:, None, None] * self._eye6))
            return Jinv, s_min, lam2
        except np.linalg.LinAlgError:   # exactly singular and undamped (damping = 0)
            return self.damped_inverse(J)

    def _limb_inverse(self, J: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``(J^#, s_min, lambda^2)`` of one limb's (m x n) Jacobian, any n (module docstring,
        "Limbs of any length"): n = m, :meth:`_damped_inverse_fast`'s square solve; n > m,
        the damped minimum-norm inverse ``J^T (J J^T + lambda^2 E)^-1``; n < m, the damped
        least-squares inverse ``(J^T J + lambda^2 E)^-1 J^T``. ``s_min`` is the smallest of
        the min(m, n) singular values and ``lambda^2`` follows it as in the square case."""
        m, n = J.shape
        if m == n == 6:
            Jinv, s_min, lam2 = self._damped_inverse_fast(J[None])
            return Jinv[0], float(s_min[0]), float(lam2[0])
        G = J @ J.T if n >= m else J.T @ J
        s_min = math.sqrt(max(float(np.linalg.eigvalsh(G)[0]), 0.0))
        lam2 = float(self._lambda_sq(np.array([s_min]))[0])
        try:
            if n == m and lam2 == 0.0:
                return np.linalg.inv(J), s_min, lam2
            Gd = G + lam2 * np.eye(G.shape[0])
            return (J.T @ np.linalg.inv(Gd) if n >= m else np.linalg.solve(Gd, J.T)), s_min, lam2
        except np.linalg.LinAlgError:   # exactly singular and undamped (damping = 0)
            return np.linalg.pinv(J), s_min, lam2

    def _head_inverse(self, J: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Damped least-squares inverse (2 x 3) of the head's 3x2 angular Jacobian, in floats."""
        a, b = J[:, 0], J[:, 1]
        g00 = float(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        g11 = float(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
        g01 = float(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
        half_tr, det = 0.5 * (g00 + g11), g00 * g11 - g01 * g01
        ev_min = half_tr - math.sqrt(max(half_tr * half_tr - det, 0.0))
        s_min = math.sqrt(max(ev_min, 0.0))
        eps = self.singular_threshold
        lam2 = self.damping ** 2 * (1.0 - (s_min / eps) ** 2) if s_min < eps else 0.0
        g00 += lam2
        g11 += lam2
        det = g00 * g11 - g01 * g01
        if det <= 1e-300:
            return np.zeros((2, 3)), s_min, lam2
        inv = np.array([[g11, -g01], [-g01, g00]]) / det
        return inv @ J.T, s_min, lam2

    # ------------------------------------------------------------ the solve

    def solve(self, q, twists36, r_ref, support_left: bool, support_right: bool) -> RmcSolution:
        """Eqs. (2), (3), (5) at configuration ``q`` (nq) for the 36 target twists.

        ``r_ref`` (3, m): the CoM reference; ``support_left``/``support_right``: support
        feet, whose commands are replaced by zero. With ``limit_joints`` the twists are
        scaled to keep the joint rates in their windows (module docstring). Raises
        ValueError naming the argument for a wrong shape or a non-finite value.
        """
        return self._solve(q, twists36, r_ref, support_left, support_right, False)

    def target_contributions(self, q, twists36, r_ref, support_left: bool,
                             support_right: bool) -> tuple[np.ndarray, np.ndarray, dict]:
        """``(v, v_0, parts)``: the unscaled solve's ``v`` (nv) split as ``v = v_0 + sum_t
        parts[t]``; ``v_0`` (nv) is the momentum term (all twists zero), ``parts`` maps each
        TARGETS name to its part (nv). Same arguments as :meth:`solve`."""
        v, v0, C = self._solve(q, twists36, r_ref, support_left, support_right, True)
        return v, v0, {t: C[:, k].copy() for k, t in enumerate(TARGETS)}

    def _solve(self, q, twists36, r_ref, support_left: bool, support_right: bool, parts: bool):
        q = self._shaped(q, self.nq, "q")
        twists = self._shaped(twists36, 6 * len(TARGETS), "twists36")
        r_ref = self._shaped(r_ref, 3, "r_ref")
        plant, ctx, W = self._plant, self._context, self._world
        A_G, p_G, mass = self.centroidal_momentum_matrix(q)   # sets q in the context

        # Jacobians of the end effectors: (6 x nv) each; their base columns are X_i.
        Js = [plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, f, self._zero3, W, W)
              for f in self._frames]
        J_head = Js[_NUM_FULL][:3, self._head_cols]                      # (3, n_head)
        X_head = Js[_NUM_FULL][:3, :6]                                   # (3, 6) = [E3 0]
        if self._stacked:
            J_full = np.array(Js[:_NUM_FULL])                            # (4, 6, nv)
            X = J_full[:, :, :6]                                         # (4, 6, 6)
            J = J_full[self._I0, self._I1, self._I2]                     # (4, 6, 6) limb columns
            Jinv, s_min, lam2 = self._damped_inverse_fast(J)
            Jinv_head, s_min_h, lam2_h = self._head_inverse(J_head)
        else:
            X = [Js[i][:, :6] for i in range(_NUM_FULL)]                 # 4 x (6, 6)
            Jinv, s_min, lam2 = [], np.empty(_NUM_FULL), np.empty(_NUM_FULL)
            for i in range(_NUM_FULL):
                Jinv_i, s_min[i], lam2[i] = self._limb_inverse(Js[i][:, self._full_cols[i]])
                Jinv.append(Jinv_i)                                      # (n_i, 6)
            Jinv_head, s_min_h, lam2_h = (self._head_inverse(J_head) if len(self._head_cols) == _HEAD_JOINTS
                                          else self._limb_inverse(J_head))

        # Commands: support feet zeroed; the head's angular part; the torso is V_B_ref.
        V_ref = twists[self._twist_index]                                # (4, 6)
        if support_right:
            V_ref[0] = 0.0
        if support_left:
            V_ref[1] = 0.0
        w_head_ref = twists[self._head_twist]
        V_B_ref = twists[self._torso_twist]

        # Eq. (2) as v = T V_B + u: T (nv x 6) has E6 in the base rows and -J_i^# X_i in
        # limb i's rows; u has J_i^# V_i_ref there (held joints: zero rows).
        T, u = self._T, self._u
        if self._stacked:
            T[self._limb_rows] = -np.matmul(Jinv, X).reshape(6 * _NUM_FULL, 6)
            T[self._head_cols] = -(Jinv_head @ X_head)
            u_limbs = np.matmul(Jinv, V_ref[:, :, None])                   # (4, 6, 1)
            u[self._limb_rows] = u_limbs.reshape(6 * _NUM_FULL)
        else:
            T[self._limb_rows] = -np.concatenate([Ji @ Xi for Ji, Xi in zip(Jinv, X)])
            T[self._head_cols] = -(Jinv_head @ X_head)
            u_limbs = np.concatenate([Ji @ V_ref[i] for i, Ji in enumerate(Jinv)])   # (sum n_i,)
            u[self._limb_rows] = u_limbs
        if self.idle_hands == "ride":
            for i in (2, 3):                      # right_arm, left_arm
                if not any_nonzero(V_ref[i]):
                    T[self._full_cols[i]] = 0.0
                    u[self._full_cols[i]] = 0.0
        u_head = Jinv_head @ w_head_ref
        u[self._head_cols] = u_head

        # Eq. (3): A_bar = A_G T = A_B - sum A_i J_i^# X_i, and sum A_i J_i^# V_i_ref = A_G u.
        A_bar = A_G @ T
        c = A_G @ u
        h_ref = np.empty(6)
        h_ref[:3] = self.L_ref
        h_ref[3:] = (mass * self.k) * (r_ref - p_G)
        rows = self.selected_rows
        SA = A_bar[rows]
        SAV = SA @ V_B_ref
        r = (h_ref - c)[rows] - SAV
        SW = SA * self._W_inv                       # S A_bar W^-1
        G = SW @ SA.T
        try:
            V_B = V_B_ref + self._W_inv * (SA.T @ np.linalg.solve(G, r))
        except np.linalg.LinAlgError:  # rank-deficient S A_bar: least-squares fallback
            sqrt_w = np.sqrt(self._W_inv)
            V_B = V_B_ref + sqrt_w * (np.linalg.pinv(SA * sqrt_w) @ r)
        v = T @ V_B + u
        if parts:
            return (v,) + self._contributions(A_G, T, SA, SW, G, SAV, h_ref, u_limbs, u_head, V_B_ref)

        scale = limiting = lo = hi = None
        if self.limit_joints:
            bounds = self._signed_bounds(q)                  # (2, n): [hi; -lo]
            hi = bounds[0]
            lo = -bounds[1]
            signed_v = self._sign2 * v[6:]                   # [v; -v]
            if any_nonzero(np.greater(signed_v, bounds)):
                v0, C = self._contributions(A_G, T, SA, SW, G, SAV, h_ref, u_limbs, u_head, V_B_ref)
                signed_v -= bounds
                scale, limiting = self._twist_scales(v0[6:], C[6:], signed_v, bounds)
                alpha = np.array(scale)
                v = v0 + C @ alpha
                V_B = v[:6]
                V_ref *= alpha[self._limb_target][:, None]
                w_head_ref = w_head_ref * scale[self._head_target]
                V_B_ref = V_B_ref * scale[self._torso_target]
        theta = v[self._full_cols] if self._stacked else [v[c] for c in self._full_cols]
        theta_head = v[self._head_cols]
        if not math.isfinite(float(v.sum())):   # a NaN/inf input propagates here: name it
            self._check_finite(q=q, twists36=twists, r_ref=r_ref)
            raise ValueError(f"q: no finite solution at this configuration (v = {v})")
        h = A_G @ v
        sigma, lam = np.empty(len(self.limbs)), np.empty(len(self.limbs))
        sigma[:_NUM_FULL], sigma[_NUM_FULL] = s_min, s_min_h
        lam[:_NUM_FULL], lam[_NUM_FULL] = lam2, lam2_h
        sol = RmcSolution(
            v=v, V_B=V_B,
            theta_dot={"right_leg": theta[0], "left_leg": theta[1], "right_arm": theta[2],
                       "left_arm": theta[3], "head": theta_head},
            h_ref=h_ref, h=h, selected_rows=rows, com=p_G, mass=mass,
            V_ref={"right_leg": V_ref[0], "left_leg": V_ref[1], "right_arm": V_ref[2],
                   "left_arm": V_ref[3], "head": w_head_ref, "torso": V_B_ref},
            sigma_min=sigma, damping_sq=lam, A_G=A_G, rate_lower=lo, rate_upper=hi,
            joint_names=self.joint_names, at_limit=np.zeros(len(self.joint_names), dtype=bool))
        if scale is not None:
            sol.twist_scale = dict(zip(TARGETS, scale))
            sol.limiting_joint = {t: self.joint_names[j] if j >= 0 else "" for t, j in zip(TARGETS, limiting)}
        return sol

    # ------------------------------------------------------------ joint limits

    def rate_window(self, q) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (one per joint, rad/s, ``joint_names`` order): the joint rate windows at ``q`` (nq).

        ``hi_j = vmax_j clamp((q_upper_j - margin - q_j) / band, 0, 1)``, ``lo_j`` mirrored
        with the lower limit: ``lo_j <= 0 <= hi_j`` always.
        """
        bounds = self._signed_bounds(q)
        return -bounds[1], bounds[0]

    def _signed_bounds(self, q) -> np.ndarray:
        """``[hi; -lo]`` (2 x n joints): each joint's largest rate toward its upper and its lower wall."""
        b = self._slope_walls2 - self._slope2 * q[7:]    # slope * (distance to the wall)
        np.maximum(b, 0.0, out=b)
        np.minimum(b, self.vmax, out=b)
        return b

    def _contributions(self, A_G, T, SA, SW, G, SAV, h_ref, u_limbs, u_head, V_B_ref):
        """``(v_0, C)``: the momentum term v_0 (nv) and the targets' parts C (nv x 6, one
        column per TARGETS entry) of the solve, ``v = v_0 + C 1`` (module docstring).

        With ``K = W^-1 SA^T G^-1`` (G = SA W^-1 SA^T): the base twist's parts are
        ``V_B,t = -K S A_G u_t`` (limbs, head), ``V_B_ref - K SA V_B_ref`` (torso) and
        ``K S h_ref`` (v_0); one solve with G gives them all.
        """
        rows = self._rows_index
        U = self._U                                # nv x 7: u_t per target (torso: 0), then 0
        U.reshape(-1)[self._U_limb_index] = u_limbs.reshape(-1)      # limb i's rows, its target's column
        U.reshape(-1)[self._U_head_index] = u_head
        B = A_G[rows] @ U                          # |S| x 7: [S A_G u_t ...; S h_ref]
        B[:, self._torso_target] = SAV             # SA V_B_ref
        B[:, 6] = h_ref[rows]
        try:
            Y = SW.T @ np.linalg.solve(G, B)       # K B (6 x 7), SW.T = W^-1 SA^T
        except np.linalg.LinAlgError:
            sqrt_w = np.sqrt(self._W_inv)
            Y = sqrt_w[:, None] * (np.linalg.pinv(SA * sqrt_w) @ B)
        Y[:, self._torso_target] -= V_B_ref        # -(V_B,t) in the first six columns
        Z = T @ Y
        C = U - Z                                  # columns 0-5: the targets' parts
        return Z[:, 6], C[:, :6]

    def _twist_scales(self, v0, C, excess, bounds) -> tuple[list, list]:
        """``(alpha, joint)`` (6 each, TARGETS order): the twist scales that keep the joint
        rates ``v0 + C alpha`` (n joints, C n x 6) within their windows, and the ``joint_names``
        index of the joint that set each scale (-1: none). ``bounds`` (2 x n): [hi; -lo];
        ``excess`` (2 x n): [v - hi; lo - v] of the unscaled rates v. See the module
        docstring. The few joints involved are handled as floats."""
        n_t, n_j = C.shape[1], C.shape[0]
        alpha, joint = [1.0] * n_t, [-1] * n_t
        moving = [t for t, m in enumerate(C.any(axis=0).tolist()) if m]    # targets with a command
        active = set()
        new = np.flatnonzero(excess.reshape(-1) > _RATE_TOL).tolist()   # side * n_j + j
        for _ in range(2 * n_j):
            for k in new:
                active.add(k)
                side, j = divmod(k, n_j)
                # the parts pushing j toward the violated wall (> 0), and the room v_0 leaves
                out = C[j].tolist() if side == 0 else (-C[j]).tolist()
                room = float(bounds[side, j]) - (float(v0[j]) if side == 0 else -float(v0[j]))
                push = sum(c for c in out if c > _PUSH_TOL)
                if push <= 0.0:            # v_0 alone: no target to scale
                    continue
                a = min(max(room / push, 0.0), 1.0)
                for t in range(n_t):
                    if out[t] > _PUSH_TOL and a < alpha[t]:
                        alpha[t], joint[t] = a, j
            if len({alpha[t] for t in moving}) <= 1:
                # One scale for every command: v = (1 - a) v_0 + a v_full is inside every window
                # that holds both v_0 and the full command's rates (windows are intervals).
                break
            excess = self._sign2 * (v0 + C @ np.array(alpha))
            excess -= bounds
            new = [k for k in np.flatnonzero(excess.reshape(-1) > _RATE_TOL).tolist() if k not in active]
            if not new:
                break
        return alpha, joint

    @staticmethod
    def _shaped(value, size: int, name: str) -> np.ndarray:
        x = np.asarray(value, dtype=float)
        if x.shape != (size,):
            if x.size == size and x.ndim == 2 and 1 in x.shape:   # a column or row vector
                x = x.reshape(size)
            else:
                raise ValueError(f"{name}: expected a vector of {size} values, got shape {x.shape}")
        return x

    @staticmethod
    def _check_finite(**inputs) -> None:
        for name, x in inputs.items():
            if not np.all(np.isfinite(x)):
                raise ValueError(f"{name}: expected finite values, got {x}")

    def integrate(self, q, v, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """``(q_next, at_limit)``: one explicit step of ``v`` from ``q``, joints clamped."""
        q_next = np.empty(self.nq)
        q_next[:4] = quaternion_step(q[:4], v[:3], dt)
        q_next[4:7] = q[4:7] + dt * v[3:6]
        joints = q[7:] + dt * v[6:]
        clip(joints, self.q_lower, self.q_upper, out=joints)
        q_next[7:] = joints
        at_limit = (joints <= self.q_lower) | (joints >= self.q_upper)
        return q_next, at_limit

    def step(self, q, twists36, r_ref, support_left: bool, support_right: bool,
             dt: float) -> tuple[np.ndarray, RmcSolution]:
        """Solves at ``q`` and integrates one step ``dt`` (s): ``(q_next, solution)``.

        The solution's ``at_limit``, ``v_realized`` and ``h_realized`` describe the
        clamped step (see the module docstring).
        """
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt: must be a positive time step in s, got {dt!r}")
        sol = self.solve(q, twists36, r_ref, support_left, support_right)
        q = np.asarray(q, dtype=float)
        q_next, at_limit = self.integrate(q, sol.v, dt)
        sol.at_limit = at_limit
        if any_nonzero(at_limit):
            v_real = sol.v.copy()
            v_real[6:] = (q_next[7:] - q[7:]) / dt
            sol.v_realized = v_real
            sol.h_realized = sol.A_G @ v_real
        else:
            sol.v_realized = sol.v
            sol.h_realized = sol.h
        return q_next, sol


def zmp_from_momentum(com: np.ndarray, P_dot: np.ndarray, mass: float, ground_height: float = 0.0,
                      g: float = GRAVITY) -> np.ndarray:
    """The ZMP (2, m) on the plane z = ``ground_height`` from the CoM and the rate of linear
    momentum, neglecting the rate of angular momentum about the CoM:
    ``p_zmp = p_c,xy - (z_c - z_g) * Pdot_xy / (Pdot_z + m g)``. With ``P_dot = 0`` it is
    the CoM's ground projection."""
    fz = float(P_dot[2]) + mass * g
    if fz <= 1e-9 * mass * g:  # free fall or worse: no ZMP, fall back to the projection
        return np.array([com[0], com[1]])
    h = float(com[2]) - ground_height
    return np.array([com[0] - h * float(P_dot[0]) / fz, com[1] - h * float(P_dot[1]) / fz])


__all__ = ["ResolvedMomentumControl", "RmcSolution", "Limb", "LIMBS", "LIMB_NAMES", "HELD_JOINTS", "limbs_of",
           "held_joints", "unsupported_structure",
           "MOMENTUM_COMPONENTS", "MOMENTUM_ROW", "DEFAULT_SELECTION", "selection_rows",
           "quaternion_step", "zmp_from_momentum"]
