"""Analytic inverse kinematics of one leg (hip yaw-roll-pitch, knee, ankle pitch-roll).

The three hip axes intersect at the hip point and the two ankle axes at the
ankle point, so the leg has Kajita's closed form (Kajita et al., *Introduction
to Humanoid Robotics*, sec. 2.5). The leg's numbers are a
:class:`~models.robot_description.LegGeometry` (default: the project's model's); the
callers reach it through ``systems/balance/leg_solver.py``, which picks this closed form or the
numeric one by the robot description. The RMC generator uses differential kinematics instead.
"""
from __future__ import annotations

import math

import numpy as np

from models.robot_description import HUMANOID, LegGeometry
from systems.scalar import norm

#: The project's model's leg (m).
HUMANOID_LEG = HUMANOID.leg
ANKLE_HEIGHT, HIP_Y, HIP_Z, SHANK, THIGH = (HUMANOID_LEG.ankle_height, HUMANOID_LEG.hip_y, HUMANOID_LEG.hip_z,
                                            HUMANOID_LEG.shank, HUMANOID_LEG.thigh)


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about x by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about y by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about z by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def hip_offset(side: str, leg: LegGeometry = HUMANOID_LEG) -> np.ndarray:
    """``side``'s hip point (3, m) in the waist frame: [0, +-hip_y, hip_z]."""
    sign = 1.0 if side == "left" else -1.0
    return np.array([0.0, sign * leg.hip_y, leg.hip_z])


def hip_point(side: str, p_WB: np.ndarray, R_WB: np.ndarray, leg: LegGeometry = HUMANOID_LEG) -> np.ndarray:
    """``side``'s hip point (3, m, W: where the three hip axes meet) for the waist pose."""
    return np.asarray(p_WB) + np.asarray(R_WB) @ hip_offset(side, leg)


def leg_ik(side: str, p_WB: np.ndarray, R_WB: np.ndarray, p_WS: np.ndarray, R_WS: np.ndarray,
           leg: LegGeometry = HUMANOID_LEG) -> np.ndarray:
    """Joint angles (6, rad: hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll).

    ``p_WB``, ``R_WB``: waist pose; ``p_WS``, ``R_WS``: the sole frame's pose
    (on the sole surface below the ankle); ``leg``: the leg's numbers. A target beyond
    reach stretches the knee (angle 0) instead of failing.
    """
    p_hip = hip_point(side, p_WB, R_WB, leg)
    p_ankle = p_WS + R_WS @ np.array([0.0, 0.0, leg.ankle_height])
    r = R_WS.T @ (p_hip - p_ankle)
    c = norm(r)
    rx, ry, rz = r.tolist()
    # scalar math on plain floats: numpy's scalar functions cost microseconds each
    a, b = leg.thigh, leg.shank
    c5 = (c * c - a * a - b * b) / (2.0 * a * b)
    knee = 0.0 if c5 >= 1.0 else (math.pi if c5 <= -1.0 else math.acos(c5))
    q6a = math.asin(min(max((a / c) * math.sin(math.pi - knee), -1.0), 1.0))
    ankle_roll = math.atan2(ry, rz)
    if ankle_roll > math.pi / 2:
        ankle_roll -= math.pi
    elif ankle_roll < -math.pi / 2:
        ankle_roll += math.pi
    sign_z = (rz > 0.0) - (rz < 0.0)
    ankle_pitch = -math.atan2(rx, sign_z * float(np.hypot(ry, rz))) - q6a  # np.hypot: math.hypot rounds differently
    R = R_WB.T @ R_WS @ rot_x(-ankle_roll) @ rot_y(-ankle_pitch - knee)
    hip_yaw = math.atan2(-R[0, 1], R[1, 1])
    cz, sz = math.cos(hip_yaw), math.sin(hip_yaw)
    hip_roll = math.atan2(R[2, 1], -R[0, 1] * sz + R[1, 1] * cz)
    hip_pitch = math.atan2(-R[2, 0], R[2, 2])
    return np.array([hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll])
