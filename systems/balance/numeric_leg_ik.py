"""Numeric inverse kinematics of one leg, for any robot description: :class:`LegIK`.

The closed form (``systems/balance/leg_ik.py``) needs hip axes that meet in a point and straight
links; JVRC-1's knee and ankle are offset, so its legs are solved here by damped Newton
(Levenberg-Marquardt: Sugihara's damping ``E(q) + w``, IEEE T-RO 2011, scaled by a
factor that follows Nielsen's gain-ratio rule) on Drake's kinematics of the sole frame
(``CalcPoseInWorld``, ``CalcJacobianSpatialVelocity``). The leg's chain (``robot.limbs[f"{side}_leg"]``, base body to sole frame) is
copied out of the robot's plant into a private plant of its own, the base welded to that
plant's world, so that every evaluation costs six joints' kinematics rather than the
whole robot's: the sole's pose is that of the robot's plant to rounding.

A solve starts from the previous solution (or a given ``q0``; the first from the
half-sitting), keeps every joint within its position limits (a step is cut at the
limits, and a joint at a limit that the error's descent direction pushes past it is left
out of the step), and stops when the sole is within ``tol_position`` (m) and
``tol_rotation`` (rad) of the target: from the previous tick's solution that is two
Newton steps. The error is e = [log(R_d R^T); p_d - p] in the base frame (rad and m
weighted alike). A target out of reach (or out of the limits' reach) ends in the nearest
pose in that least-squares sense (a local minimum of e.e within the limits), never NaN;
:attr:`LegIK.converged` tells which it was. A solve that ends short of its target starts
once more from the half-sitting and keeps the nearer result: a start with the knee
stretched (after a target out of reach, say) is a saddle of e.e that Newton's steps
cannot leave on their own.
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, JacobianWrtVariable, RevoluteJoint, SpatialInertia

from models.robot_description import SIDES, RobotDescription

_KQDOT = JacobianWrtVariable.kQDot
_ZERO3 = np.zeros(3)
try:   # numpy's solver without np.linalg.solve's checks (a few µs instead of ~15 here);
    # the damped normal matrix is positive definite, so there is nothing to check
    from numpy.linalg._umath_linalg import solve1 as _solve
except ImportError:  # pragma: no cover
    _solve = np.linalg.solve


def make_robot_plant(robot: RobotDescription) -> MultibodyPlant:
    """A continuous, finalized plant holding only ``robot`` (loaded offline through its
    package.xml): a reference model for kinematics (``humanoid_model.make_reference_plant``)."""
    from systems.humanoid_model import make_reference_plant

    return make_reference_plant(robot)


def _rotation_log(R: np.ndarray) -> np.ndarray:
    """The rotation vector (3, rad) of rotation matrix ``R``: log(R), axis times angle in [0, pi]."""
    R = np.asarray(R, dtype=float)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])   # 2 sin(theta) n
    c = min(max(0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0), -1.0), 1.0)
    s = 0.5 * math.sqrt(float(v @ v))
    theta = math.atan2(s, c)
    if c > -0.99:
        return v * (0.5 if s < 1e-12 else theta / (2.0 * s))
    # near a half turn v loses the axis: n n^T = (sym(R) - c I) / (1 - c)
    nn = (0.5 * (R + R.T) - c * np.eye(3)) / (1.0 - c)
    k = int(np.argmax(np.diag(nn)))
    n = nn[:, k] / math.sqrt(max(nn[k, k], 1e-300))
    n /= np.linalg.norm(n)
    if n @ v < 0.0:
        n = -n
    return n * theta


def _pose(X) -> tuple[np.ndarray, np.ndarray]:
    """(p (3), R (3x3)) of a RigidTransform or of a (p, R) pair (R a matrix or RotationMatrix)."""
    if isinstance(X, RigidTransform):
        M = X.GetAsMatrix34()
        return M[:, 3], M[:, :3]
    p, R = X
    if isinstance(R, RotationMatrix):
        R = R.matrix()
    return np.asarray(p, dtype=float).reshape(3), np.asarray(R, dtype=float).reshape(3, 3)


class LegIK:
    """Inverse kinematics of ``robot``'s ``side`` leg: base pose and sole pose in, the
    leg's joint angles (6, rad, in ``robot.limbs[f"{side}_leg"]``'s order) out. (Any
    chain of revolute joints from the base body to the sole frame is accepted; with
    fewer than six joints a solve is a least-squares one.)

    ``plant``: a finalized plant holding the robot (read once, for the chain's frames,
    axes and limits; see :func:`make_robot_plant`). ``tol_position`` (m),
    ``tol_rotation`` (rad): when a solve has converged; ``max_iterations``: at most that
    many Newton steps (per start); ``damping``: the constant part ``w`` of the damping
    (m², rad²); ``reseed``: a solve that ends short of its target starts once more from the
    half-sitting (the seed) and keeps the nearer of the two.
    """

    def __init__(self, plant: MultibodyPlant, robot: RobotDescription, side: str, *,
                 tol_position: float = 1e-9, tol_rotation: float = 1e-9, max_iterations: int = 100,
                 damping: float = 1e-9, reseed: bool = True):
        if side not in SIDES:
            raise ValueError(f"side: {side!r} is not allowed; must be one of {', '.join(SIDES)}")
        self.robot, self.side = robot, side
        self.joint_names: tuple[str, ...] = tuple(robot.limbs[f"{side}_leg"])
        self.tol_position, self.tol_rotation = float(tol_position), float(tol_rotation)
        self.max_iterations, self.damping, self.reseed = int(max_iterations), float(damping), bool(reseed)
        self._leg = MultibodyPlant(0.0)
        base = plant.GetBodyByName(robot.base_body)
        sole = plant.GetFrameByName(robot.sole_frames[side])
        bodies = {base.index(): self._leg.world_body()}
        joints = []
        for name in self.joint_names:
            joint = plant.GetJointByName(name)
            if not isinstance(joint, RevoluteJoint):
                raise ValueError(f"{robot.name}: leg joint {name!r} is a {joint.type_name()} joint, not revolute")
            parent = bodies.get(joint.parent_body().index())
            if parent is None:
                raise ValueError(f"{robot.name}: {side} leg joint {name!r} does not hang from "
                                 f"{robot.base_body!r} through the joints before it")
            child = self._leg.AddRigidBody(joint.child_body().name(), SpatialInertia.SolidSphereWithMass(1.0, 0.05))
            bodies[joint.child_body().index()] = child
            F = self._leg.AddFrame(FixedOffsetFrame(f"{name}_parent", parent.body_frame(),
                                                    joint.frame_on_parent().GetFixedPoseInBodyFrame()))
            M = self._leg.AddFrame(FixedOffsetFrame(f"{name}_child", child.body_frame(),
                                                    joint.frame_on_child().GetFixedPoseInBodyFrame()))
            joints.append(self._leg.AddJoint(RevoluteJoint(
                name, F, M, joint.revolute_axis(), joint.position_lower_limits()[0],
                joint.position_upper_limits()[0])))
        if sole.body().index() != plant.GetJointByName(self.joint_names[-1]).child_body().index():
            raise ValueError(f"{robot.name}: sole frame {sole.name()!r} is not on the {side} leg's last link")
        self._sole = self._leg.AddFrame(FixedOffsetFrame(sole.name(), joints[-1].child_body().body_frame(),
                                                         sole.GetFixedPoseInBodyFrame()))
        self._leg.Finalize()
        self._world = self._leg.world_frame()
        n = len(joints)
        #: the leg plant's positions are the chain's, in order (a chain is numbered root first)
        assert [j.position_start() for j in joints] == list(range(n)), "leg chain not numbered root first"
        self._eye = np.eye(n)
        self._context = self._leg.CreateDefaultContext()
        self.lower = np.array([j.position_lower_limits()[0] for j in joints])
        self.upper = np.array([j.position_upper_limits()[0] for j in joints])
        self._lower, self._upper = self.lower.tolist(), self.upper.tolist()
        half = robot.half_sitting
        #: the first warm start, and the second start of a solve that ends short of its target
        self._seed = np.clip(np.array([float(half.get(j, 0.0)) for j in self.joint_names]), self.lower, self.upper)
        self._q = self._seed.copy()
        #: after a solve: whether it met the tolerances, its Newton steps and its final
        #: position (m) and rotation (rad) errors
        self.converged, self.iterations = False, 0
        self.position_error = self.rotation_error = math.inf

    # ---- forward kinematics -------------------------------------------------------
    def forward(self, q) -> RigidTransform:
        """X_BS: the sole frame's pose in the base body's frame for the leg's joints ``q`` (6, rad)."""
        self._leg.SetPositions(self._context, np.asarray(q, dtype=float))
        return self._sole.CalcPoseInWorld(self._context)

    def forward_in_world(self, X_WB, q) -> RigidTransform:
        """X_WS: the sole frame's pose in W for base pose ``X_WB`` and the leg's joints ``q`` (6)."""
        p, R = _pose(X_WB)
        return RigidTransform(RotationMatrix(R), p) @ self.forward(q)

    # ---- inverse kinematics -------------------------------------------------------
    @property
    def last_solution(self) -> np.ndarray:
        """The warm start of the next solve: the previous solution (first: the half-sitting)."""
        return self._q.copy()

    def solve(self, X_WB, X_WS, q0=None) -> np.ndarray:
        """The leg's joints (6, rad) putting the sole at ``X_WS`` with the base at ``X_WB``
        (each a RigidTransform or a (p, R) pair, in W); from ``q0`` if given, else from
        the previous solution."""
        if isinstance(X_WB, RigidTransform) and isinstance(X_WS, RigidTransform):
            return self._solve(X_WB.InvertAndCompose(X_WS).GetAsMatrix34(), q0)
        p_WB, R_WB = _pose(X_WB)
        p_WS, R_WS = _pose(X_WS)
        R_BW = R_WB.T
        return self._solve(np.c_[R_BW @ R_WS, R_BW @ (p_WS - p_WB)], q0)

    def solve_in_base(self, X_BS, q0=None) -> np.ndarray:
        """As :meth:`solve`, the sole pose ``X_BS`` given in the base body's frame."""
        if isinstance(X_BS, RigidTransform):
            return self._solve(X_BS.GetAsMatrix34(), q0)
        p, R = _pose(X_BS)
        return self._solve(np.c_[R, p], q0)

    def _error(self, q, target):
        """(e (6), e_r.e_r, e_p.e_p) at joints ``q`` for ``target`` ([R_d | p_d] as 3 lists
        of 4): e = [e_r; e_p], the sole's rotation error e_r = log(R_d R^T) (rad) and
        position error e_p = p_d - p (m), both in B; leaves the context at ``q``. Scalar
        math on floats: numpy's calls on 3-vectors cost microseconds each."""
        self._leg.SetPositions(self._context, q)
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = \
            self._sole.CalcPoseInWorld(self._context).GetAsMatrix34().tolist()
        (d00, d01, d02, qx), (d10, d11, d12, qy), (d20, d21, d22, qz) = target
        # R_d R^T: its trace and its skew part, 2 sin(theta) n
        c = 0.5 * (d00 * r00 + d01 * r01 + d02 * r02 + d10 * r10 + d11 * r11 + d12 * r12
                   + d20 * r20 + d21 * r21 + d22 * r22 - 1.0)
        if c > -0.99:
            vx = (d20 * r10 + d21 * r11 + d22 * r12) - (d10 * r20 + d11 * r21 + d12 * r22)
            vy = (d00 * r20 + d01 * r21 + d02 * r22) - (d20 * r00 + d21 * r01 + d22 * r02)
            vz = (d10 * r00 + d11 * r01 + d12 * r02) - (d00 * r10 + d01 * r11 + d02 * r12)
            s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
            f = 0.5 if s < 1e-12 else math.atan2(s, c) / (2.0 * s)
            ex, ey, ez = f * vx, f * vy, f * vz
        else:           # near a half turn, where the skew part loses the axis
            R = np.array([[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]])
            D = np.array([[d00, d01, d02], [d10, d11, d12], [d20, d21, d22]])
            ex, ey, ez = _rotation_log(D @ R.T).tolist()
        dx, dy, dz = qx - px, qy - py, qz - pz
        return (np.array([ex, ey, ez, dx, dy, dz]), ex * ex + ey * ey + ez * ez, dx * dx + dy * dy + dz * dz)

    def _solve(self, target: np.ndarray, q0) -> np.ndarray:
        """Joints for the sole pose ``target`` = [R_BS | p_BS] (3x4) from ``q0`` or the
        previous solution; if that ends short of the target, once more from the seed."""
        lo, hi = self.lower, self.upper
        if q0 is None:
            q = self._q
        else:
            q = np.asarray(q0, dtype=float).reshape(len(self._q))
            q = np.minimum(np.maximum(np.where(np.isfinite(q), q, self._q), lo), hi)
        target = np.asarray(target, dtype=float).tolist()
        start = q
        q, rr, pp, converged, it = self._iterate(start, target)
        if not converged and self.reseed and it > 0 and (start != self._seed).any():
            # a start at a stretched knee (the error's gradient along it vanishes) or in a
            # corner of the limits can end in a saddle: try the half-sitting, keep the better
            q2, rr2, pp2, converged, it2 = self._iterate(self._seed, target)
            it += it2
            if rr2 + pp2 < rr + pp:
                q, rr, pp = q2, rr2, pp2
            else:
                converged = False
        self.converged, self.iterations = converged, it
        self.rotation_error, self.position_error = math.sqrt(rr), math.sqrt(pp)
        self._q = q
        return q.copy()

    def _iterate(self, q, target):
        """Damped Newton from ``q``: (q, e_r.e_r, e_p.e_p, converged, Newton steps)."""
        lo, hi, lol, hil = self.lower, self.upper, self._lower, self._upper
        error, jacobian, context, sole, world = self._error, self._leg.CalcJacobianSpatialVelocity, \
            self._context, self._sole, self._world
        e, rr, pp = error(q, target)
        ee = rr + pp
        if not ee < math.inf:           # a target with NaN or inf in it: stay where we are
            return q, rr, pp, False, 0
        tol_r2, tol_p2, w = self.tol_rotation ** 2, self.tol_position ** 2, self.damping
        it, mu, nu = 0, 1.0, 2.0
        while True:
            if rr <= tol_r2 and pp <= tol_p2:
                return q, rr, pp, True, it
            if it >= self.max_iterations:
                return q, rr, pp, False, it
            it += 1
            # the context holds q: the sole's spatial velocity Jacobian in B, w.r.t. the joints
            J = jacobian(context, _KQDOT, sole, _ZERO3, world, world)
            Jt = J.T
            JtJ, g = Jt @ J, Jt @ e     # g: the cost e.e's descent direction, -1/2 its gradient
            if any(a <= b or a >= c for a, b, c in zip(q.tolist(), lol, hil)):
                # a joint at a limit that the descent direction pushes past it is held there
                free = ~(((q <= lo) & (g < 0.0)) | ((q >= hi) & (g > 0.0)))
                if not free.all():
                    JtJ, g = np.where(np.outer(free, free), JtJ, 0.0), np.where(free, g, 0.0)
            # Sugihara's damping E(q) + w, scaled by mu, which follows the ratio rho of
            # the error's drop to the linear model's (Nielsen's rule): near the target
            # rho ~ 1 and mu shrinks; far from reach, where E(q) stays large and the
            # linear model is poor, mu settles where the steps are good ones
            for _ in range(40):
                lam = mu * (0.5 * ee + w)
                dq = _solve(JtJ + lam * self._eye, g)
                q_new = q + dq
                if not all(b <= a <= c for a, b, c in zip(q_new.tolist(), lol, hil)):
                    # cut at the limits (and never a NaN into the plant)
                    q_new = np.minimum(np.maximum(np.where(np.isfinite(q_new), q_new, q), lo), hi)
                    dq = q_new - q
                e_new, rr_new, pp_new = error(q_new, target)
                ee_new = rr_new + pp_new
                if ee_new < ee:
                    # the linear model predicts a drop of ee - |e - J dq|^2 <= ee, so a drop
                    # to below ee/16 means rho >= 15/16, where Nielsen's factor is 1/3
                    if ee_new <= 0.0625 * ee:
                        mu = max(mu / 3.0, 1e-12)
                    else:
                        r = e - J @ dq
                        predicted = ee - float(r @ r)
                        rho = (ee - ee_new) / predicted if predicted > 0.0 else 1.0
                        mu = max(mu * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), 1e-12)
                    nu = 2.0
                    break
                mu, nu = min(mu * nu, 1e30), min(2.0 * nu, 1e6)
            else:                       # no step lowers the error: the nearest pose found
                return q, rr, pp, False, it
            # a step that hardly lowers the error: the least squares' minimum (out of reach)
            stalled = ee - ee_new <= 1e-12 * ee
            q, e, rr, pp, ee = q_new, e_new, rr_new, pp_new, ee_new
            if stalled and not (rr <= tol_r2 and pp <= tol_p2):
                return q, rr, pp, False, it


def leg_iks(plant: MultibodyPlant, robot: RobotDescription, **options) -> dict[str, LegIK]:
    """Both legs' solvers, by side (``options`` as :class:`LegIK`'s)."""
    return {side: LegIK(plant, robot, side, **options) for side in SIDES}
