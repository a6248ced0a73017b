"""The legs' inverse kinematics, chosen by the robot description: :func:`make_leg_solver`.

A robot whose legs have the closed form (``robot.leg``, a
:class:`~models.robot_description.LegGeometry`: hip axes meeting in a point, straight
links) gets :class:`ClosedFormLegSolver`, ``systems/balance/leg_ik.py``'s Kajita solution; any
other six-joint leg gets :class:`NumericLegSolver`, ``systems/balance/numeric_leg_ik.py``'s damped
Newton on the plant's kinematics. Both answer the same questions:

* ``solve(side, p_WB, R_WB, p_WS, R_WS)``: the leg's joints (6, rad, in the order of
  ``robot.limbs[f"{side}_leg"]``) for the base pose and the sole frame's pose (m, W);
* ``hip_offset(side)`` (3, m, base frame) and ``hip_point(side, p_WB, R_WB)`` (3, m, W):
  where the hip axes meet;
* ``ankle_height`` (m): the ankle axes above the sole frame's origin, along its z axis;
* ``leg_length`` (m): the hip-to-ankle distance with the leg straight, the longest reach.

The closed form's numbers are the description's; the numeric solver's are measured
from the plant at the zero configuration.
"""
from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from models.robot_description import KAJITA_LEG_ROLES, SIDES, RobotDescription
from systems.balance.leg_ik import hip_offset, hip_point, leg_ik
from systems.balance.numeric_leg_ik import leg_iks


class ClosedFormLegSolver:
    """The legs of ``robot`` (its ``leg`` geometry, joints in Kajita's order) in closed form
    (``systems/balance/leg_ik.py``); stateless."""

    def __init__(self, robot: RobotDescription):
        if robot.leg is None:
            raise ValueError(f"{robot.name}: the closed-form leg IK needs the description's leg geometry (leg)")
        if tuple(robot.leg_roles) != KAJITA_LEG_ROLES:
            raise ValueError(f"{robot.name}: the closed-form leg IK needs leg joints ordered "
                             f"{', '.join(KAJITA_LEG_ROLES)}; got {', '.join(robot.leg_roles)}")
        self.robot = robot
        self.leg = robot.leg
        self.ankle_height = self.leg.ankle_height
        self.leg_length = self.leg.thigh + self.leg.shank

    def hip_offset(self, side: str) -> np.ndarray:
        """``side``'s hip point (3, m) in the base frame."""
        return hip_offset(side, self.leg)

    def hip_point(self, side: str, p_WB, R_WB) -> np.ndarray:
        """``side``'s hip point (3, m, W) for the base pose (``p_WB`` m, ``R_WB`` 3x3)."""
        return hip_point(side, p_WB, R_WB, self.leg)

    def solve(self, side: str, p_WB, R_WB, p_WS, R_WS) -> np.ndarray:
        """The ``side`` leg's joints (6, rad) putting its sole frame at (``p_WS``, ``R_WS``)
        with the base at (``p_WB``, ``R_WB``) (m, 3x3, W). Beyond reach the knee stretches."""
        return leg_ik(side, p_WB, R_WB, p_WS, R_WS, self.leg)


class NumericLegSolver:
    """The legs of ``robot`` solved numerically (``systems/balance/numeric_leg_ik.py``'s
    :class:`~systems.balance.numeric_leg_ik.LegIK`, one per side, each warm-started from its last
    solution: give each caller a solver of its own). ``plant``: a finalized plant holding
    the robot (read once: the legs' chains, limits and the geometry below). ``options``:
    LegIK's keywords."""

    def __init__(self, plant: MultibodyPlant, robot: RobotDescription, **options):
        self.robot = robot
        self._ik = leg_iks(plant, robot, **options)
        geometry = {side: measure_leg(plant, robot, side) for side in SIDES}
        self._hip_offset = {side: g[0] for side, g in geometry.items()}
        self.ankle_height = float(np.mean([g[1] for g in geometry.values()]))
        self.leg_length = float(np.mean([g[2] for g in geometry.values()]))

    def hip_offset(self, side: str) -> np.ndarray:
        """``side``'s hip point (3, m) in the base frame (measured)."""
        return self._hip_offset[side].copy()

    def hip_point(self, side: str, p_WB, R_WB) -> np.ndarray:
        """``side``'s hip point (3, m, W) for the base pose (``p_WB`` m, ``R_WB`` 3x3)."""
        return np.asarray(p_WB) + np.asarray(R_WB) @ self._hip_offset[side]

    def solve(self, side: str, p_WB, R_WB, p_WS, R_WS) -> np.ndarray:
        """The ``side`` leg's joints (6, rad) putting its sole frame at (``p_WS``, ``R_WS``)
        with the base at (``p_WB``, ``R_WB``) (m, 3x3, W), within the joint limits; beyond
        reach the nearest pose (``LegIK.converged`` false)."""
        return self._ik[side].solve((p_WB, R_WB), (p_WS, R_WS))

    @property
    def iks(self) -> dict:
        """The per-side :class:`~systems.balance.numeric_leg_ik.LegIK` (their convergence reports)."""
        return self._ik


def make_leg_solver(plant: MultibodyPlant | None, robot: RobotDescription):
    """The leg solver for ``robot``: the closed form when ``robot.leg`` is given (``plant``
    may then be None), else the numeric one on ``plant`` (a finalized plant holding the robot)."""
    if robot.leg is not None:
        return ClosedFormLegSolver(robot)
    if plant is None:
        raise ValueError(f"{robot.name}: its legs have no closed form; the numeric leg IK needs the robot's plant")
    return NumericLegSolver(plant, robot)


def _nearest_point_to_axes(points, axes) -> np.ndarray:
    """The point (3) nearest, in least squares, to the lines through ``points`` along ``axes``."""
    A, b = np.zeros((3, 3)), np.zeros(3)
    for p, u in zip(points, axes):
        P = np.eye(3) - np.outer(u, u)
        A += P
        b += P @ p
    return np.linalg.lstsq(A, b, rcond=None)[0]


def measure_leg(plant: MultibodyPlant, robot: RobotDescription, side: str) -> tuple[np.ndarray, float, float]:
    """(hip offset (3, m, base frame), ankle height (m), leg length (m)) of ``side``'s leg,
    at the zero configuration: the hip point is the point nearest the axes of the joints
    whose ``robot.leg_roles`` start with ``hip_``, the ankle point that of the ``ankle_``
    ones; the ankle height is the ankle point's height in the sole frame, the leg length
    the hip-to-ankle distance (the leg straight)."""
    context = plant.CreateDefaultContext()
    base = plant.GetBodyByName(robot.base_body).body_frame()
    sole = plant.GetFrameByName(robot.sole_frames[side])
    points, axes = {"hip": [], "ankle": []}, {"hip": [], "ankle": []}
    for name, role in zip(robot.limbs[f"{side}_leg"], robot.leg_roles):
        part = role.split("_")[0]
        if part not in points:
            continue
        joint = plant.GetJointByName(name)
        X_BJ = joint.frame_on_child().CalcPose(context, base)
        points[part].append(X_BJ.translation())
        axes[part].append(X_BJ.rotation().matrix() @ joint.revolute_axis())
    if not (points["hip"] and points["ankle"]):
        raise ValueError(f"{robot.name}: leg_roles must name hip_ and ankle_ joints, got {robot.leg_roles}")
    p_hip = _nearest_point_to_axes(points["hip"], axes["hip"])
    p_ankle = _nearest_point_to_axes(points["ankle"], axes["ankle"])
    X_SB = base.CalcPose(context, sole)
    ankle_height = float(X_SB.multiply(p_ankle)[2])
    return p_hip, ankle_height, float(np.linalg.norm(p_hip - p_ankle))
