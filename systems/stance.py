"""Initial stances: foot placements and a CoM target turned into a full configuration."""
from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant

from models.robot_description import HUMANOID, RobotDescription
from systems.balance.leg_solver import make_leg_solver


def sole_pose(xy_yaw, lift: float = 0.0) -> RigidTransform:
    """The pose X_WS of a sole at [x, y, yaw] (m, m, rad), ``lift`` m above the ground."""
    x, y, yaw = xy_yaw
    return RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, lift])


def solve_stance(plant: MultibodyPlant, context, *, X_WSl: RigidTransform, X_WSr: RigidTransform,
                 com_target_xy: np.ndarray | None, waist_height: float, waist_yaw: float = 0.0,
                 other_joints: dict[str, float] | None = None, iterations: int = 30,
                 robot: RobotDescription = HUMANOID) -> np.ndarray:
    """Generalized positions [quat; p_WB; joints] of ``robot`` (in ``plant``) with the soles
    at the given poses, the legs solved by the robot's leg solver (``systems/balance/leg_solver.py``).

    The waist is upright at ``waist_height`` with yaw ``waist_yaw``; its x, y are
    iterated so that the CoM's ground projection is at ``com_target_xy`` (m, W), or,
    when that is None, so that the waist is above the midpoint of the soles. The other
    joints are ``other_joints`` (rad, by name; the rest 0).
    ``context`` is a scratch context of ``plant`` (modified).
    """
    legs = make_leg_solver(plant, robot)
    leg_slices = {side: robot.limb_slice(f"{side}_leg") for side in ("left", "right")}
    joints = robot.joint_vector(other_joints or {})
    R_WB = RotationMatrix.MakeZRotation(waist_yaw)
    p_WB = np.r_[0.5 * (X_WSl.translation()[:2] + X_WSr.translation()[:2]), waist_height]
    q = np.zeros(plant.num_positions())
    q[:4] = R_WB.ToQuaternion().wxyz()
    for _ in range(iterations):
        for side, X in (("left", X_WSl), ("right", X_WSr)):
            joints[leg_slices[side]] = legs.solve(side, p_WB, R_WB.matrix(), X.translation(), X.rotation().matrix())
        q[4:7] = p_WB
        q[7:] = joints
        plant.SetPositions(context, q)
        if com_target_xy is None:
            break
        error = np.asarray(com_target_xy) - plant.CalcCenterOfMassPositionInWorld(context)[:2]
        if np.linalg.norm(error) < 1e-9:
            break
        p_WB[:2] += error
    return q


def com_target(stance_com_over: str, X_WSl: RigidTransform, X_WSr: RigidTransform,
               robot: RobotDescription = HUMANOID) -> np.ndarray:
    """Ground point (2, m) over which the CoM starts: a sole centre of ``robot`` or the midpoint of both."""
    c_l = X_WSl.multiply(np.r_[robot.sole_center("left"), 0.0])[:2]
    c_r = X_WSr.multiply(np.r_[robot.sole_center("right"), 0.0])[:2]
    return {"left": c_l, "right": c_r, "center": 0.5 * (c_l + c_r)}[stance_com_over]
