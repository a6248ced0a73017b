"""The humanoid the controllers run, and how to load it.

What the code knows of a model is its robot description
(:class:`models.robot_description.RobotDescription`); this module loads a described
model into a plant offline (:func:`add_humanoid`, :func:`make_reference_plant`) and reads
its joints' limits. Its constants name the parts of the project's model,
:data:`models.robot_description.HUMANOID`, the way older callers use them (joint names in
actuator order, joint groups for gains, leg slices, the sole polygon, frame names and
the half-sitting posture): they are the defaults of the systems' ``robot`` argument, which
every system reads instead.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pydrake
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from models.robot_description import HUMANOID, RobotDescription

ROBOT = HUMANOID
PACKAGE_XML = ROBOT.package_xml
MODEL_URL = ROBOT.model_url

LEG_JOINTS = tuple(name[2:] for name in ROBOT.limbs["left_leg"])
ARM_JOINTS = tuple(name[2:] for name in ROBOT.limbs["left_arm"])
#: Actuated joints in actuator (and generalized position) order, HRP-2's order.
JOINT_NAMES: tuple[str, ...] = ROBOT.joint_names
NUM_JOINTS = ROBOT.num_joints  # 30
#: Each leg's joints within the joint positions.
LEG_SLICES = {side: ROBOT.limb_slice(f"{side}_leg") for side in ("right", "left")}
#: Joint groups for PD gains (scenario ``pd_gains``).
JOINT_GROUPS: dict[str, tuple[str, ...]] = ROBOT.joint_groups

BASE_BODY = ROBOT.base_body
SOLE_FRAMES = ROBOT.sole_frames
HAND_FRAMES = ROBOT.hand_frames

#: Support polygon of a sole about its ankle, in the sole frame (m): SOLE_X (both feet)
#: and SOLE_Y[side]; ANKLE_HEIGHT (m), the ankle axis above the sole.
SOLE_X, SOLE_Y = ROBOT.sole_x, ROBOT.sole_y
ANKLE_HEIGHT = ROBOT.leg.ankle_height
MODEL_HEIGHT = ROBOT.model_height   # m, standing straight (all joints zero)
MODEL_MASS = 58.0     # kg, what the generator's links add up to (tests/test_humanoid_model.py)

sole_corners = ROBOT.sole_corners
sole_center = ROBOT.sole_center

#: Half-sitting: knees bent, torso upright, CoM above the centre of the feet.
HALF_SITTING: dict[str, float] = ROBOT.half_sitting


def _package_map_network_allowed() -> bool:
    allow = os.environ.get("DRAKE_ALLOW_NETWORK")
    if allow is None:
        return True
    parts = allow.split(":")
    return "none" not in parts and "package_map" in parts


def prepare_offline_package_map() -> None:
    """Lets Drake's Parser be constructed when package_map networking is disabled.

    A pip-installed Drake registers the remote package ``drake_models`` in every
    default PackageMap, and with ``DRAKE_ALLOW_NETWORK`` excluding ``package_map``
    the Parser's constructor throws unless that archive is in Drake's download
    cache. We never use ``drake_models``, so when networking is off and the
    archive is not cached, we point ``XDG_CACHE_HOME`` (read by Drake at each
    lookup) at a private directory holding an empty stand-in for it. The user's own
    cache is never written.
    """
    if _package_map_network_allowed():
        return
    spec_path = Path(pydrake.__file__).parent / "share/drake/multibody/parsing/drake_models.json"
    if not spec_path.exists():
        return
    spec = json.loads(spec_path.read_text())
    # Drake's cache key: the archive's sha256, then that of its strip_prefix.
    key = spec["sha256"]
    if spec.get("strip_prefix"):
        key += "-" + hashlib.sha256(spec["strip_prefix"].encode()).hexdigest()
    current = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    if (Path(current) / "drake" / "package_map" / key).is_dir():
        return
    private = Path(tempfile.gettempdir()) / "stable_foot_teleop_offline_cache"
    stub = private / "drake" / "package_map" / key
    stub.mkdir(parents=True, exist_ok=True)
    (stub / "package.xml").write_text(
        '<?xml version="1.0"?><package format="2"><name>drake_models</name><version>0.0.0</version>'
        '<description>offline stand-in (see systems/humanoid_model.py)</description>'
        '<maintainer email="none@example.invalid">none</maintainer><license>none</license></package>\n')
    os.environ["XDG_CACHE_HOME"] = str(private)


def add_humanoid(plant: MultibodyPlant, *, name: str | None = None, robot: RobotDescription = ROBOT):
    """Adds ``robot``'s model to ``plant`` (offline, via its package.xml), parsed under the
    scope ``name`` (default: the robot's name); returns its model instance."""
    prepare_offline_package_map()
    parser = Parser(plant, robot.name if name is None else name)
    parser.package_map().AddPackageXml(str(robot.package_xml))
    (instance,) = parser.AddModels(url=robot.model_url)
    return instance


def make_reference_plant(robot: RobotDescription = ROBOT) -> MultibodyPlant:
    """A continuous (time_step 0), finalized plant holding only ``robot``: the
    controllers' reference model, for kinematics and momentum, never simulated."""
    plant = MultibodyPlant(0.0)
    add_humanoid(plant, robot=robot)
    plant.Finalize()
    return plant


joint_vector = ROBOT.joint_vector


def standing_positions(plant: MultibodyPlant, context, joints: np.ndarray,
                       *, ground_height: float = 0.0, robot: RobotDescription = ROBOT) -> np.ndarray:
    """Full generalized positions [quat_WB; p_WB; joints] that put the soles on the ground.

    The waist is placed upright with its yaw zero, so that the midpoint of the two
    ankles is above the world origin and the lower sole touches ``ground_height``.
    ``context`` is a scratch context of ``plant`` (it is modified).
    """
    q = np.zeros(plant.num_positions())
    q[0] = 1.0
    q[7:] = joints
    plant.SetPositions(context, q)
    p_l = plant.GetFrameByName(robot.sole_frames["left"]).CalcPoseInWorld(context).translation()
    p_r = plant.GetFrameByName(robot.sole_frames["right"]).CalcPoseInWorld(context).translation()
    mid = 0.5 * (p_l + p_r)
    q[4:6] = -mid[:2]
    q[6] = ground_height - min(p_l[2], p_r[2])
    plant.SetPositions(context, q)
    return q


def _per_joint(plant, value, default: float) -> np.ndarray:
    """``value(joint)`` of each one-position joint, in the order of the joint commands (the
    plant's positions after the floating base: one robot in the plant); ``default`` elsewhere."""
    out = np.full(plant.num_positions() - 7, default)
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_positions() == 1:
            out[joint.position_start() - 7] = value(joint)
    return out


def joint_position_limits(plant) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) (one per joint, rad): each joint's declared position limits, in the order of
    the joint commands (the plant's positions after the floating base)."""
    return (_per_joint(plant, lambda j: j.position_lower_limits()[0], -np.inf),
            _per_joint(plant, lambda j: j.position_upper_limits()[0], np.inf))


def joint_velocity_limits(plant) -> np.ndarray:
    """(one per joint, rad/s) each joint's declared velocity limit, in the order of the joint commands
    (the plant's positions after the floating base)."""
    return _per_joint(plant, lambda j: j.velocity_upper_limits()[0], np.inf)
