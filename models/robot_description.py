"""What the controllers know of a humanoid, in one object: :class:`RobotDescription`.

A description names the model (its URL in the models' package), its floating base, its
actuated joints in the plant's order (the generalized positions after the floating
base), the joint groups that share PD gains, the limb chains (root to tip, any length),
the sole, hand and head frames, each sole's support polygon in its sole frame, the leg
geometry the closed-form leg IK uses, the half-sitting posture and the stance ranges a
scenario may ask for. Mass and joint limits are not here: they are read from the plant.

:data:`HUMANOID` is the project's own HRP-2-class model (``models/humanoid``); its
generator, ``models/make_humanoid.py``, writes the SDF from the same numbers.
"""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MODELS_DIR = Path(__file__).resolve().parent
SIDES = ("left", "right")


@dataclass(frozen=True)
class LegGeometry:
    """A leg whose hip axes meet in one point and whose links are straight (m):
    ``hip_y``, ``hip_z``, the hip point from the base origin (left; the right mirrored);
    ``thigh``, ``shank``, the link lengths; ``ankle_height``, the ankle axes above the sole."""
    hip_y: float
    hip_z: float
    thigh: float
    shank: float
    ankle_height: float


@dataclass(frozen=True)
class RobotDescription:
    """One humanoid, as the controllers see it (lengths in m, angles in rad)."""
    name: str
    model_url: str                      #: ``package://`` URL of the model
    package_xml: Path                   #: the package.xml that resolves it offline
    base_body: str                      #: the floating base
    joint_names: tuple                  #: actuated joints, in the plant's position order
    joint_groups: dict                  #: PD-gain group -> joint names
    limbs: dict                         #: chain name -> joint names, root to tip
    sole_frames: dict                   #: side -> frame on the sole surface below the ankle
    hand_frames: dict                   #: side -> frame at the palm
    head_frame: str
    sole_x: tuple                       #: (back, front) of each sole's polygon in its frame
    sole_y: dict                        #: side -> (right edge, left edge) in its frame
    leg: LegGeometry
    half_sitting: dict = field(default_factory=dict)   #: joint -> rad (others 0)
    waist_height_range: tuple = (0.5, 0.78)            #: open range a stance may ask for
    model_height: float = 0.0           #: standing straight, all joints zero

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    def sole_corners(self, side: str) -> np.ndarray:
        """The four corners (4x2) of ``side``'s sole polygon in its sole frame, counter-clockwise."""
        (x0, x1), (y0, y1) = self.sole_x, self.sole_y[side]
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])

    def sole_center(self, side: str) -> np.ndarray:
        """Centre (2) of ``side``'s sole polygon in its sole frame."""
        return self.sole_corners(side).mean(axis=0)

    def limb_slice(self, limb: str) -> slice:
        """The limb's joints within the joint vector (they are contiguous, root first)."""
        joints = self.limbs[limb]
        start = self.joint_names.index(joints[0])
        if self.joint_names[start:start + len(joints)] != tuple(joints):
            raise ValueError(f"{self.name}: limb {limb!r} is not contiguous in the joint order")
        return slice(start, start + len(joints))

    def joint_vector(self, values: dict) -> np.ndarray:
        """A joint vector from a {joint name: rad} dict (missing joints are 0)."""
        unknown = set(values) - set(self.joint_names)
        if unknown:
            raise ValueError(f"unknown joint name(s) {sorted(unknown)}; allowed: {', '.join(self.joint_names)}")
        return np.array([float(values.get(n, 0.0)) for n in self.joint_names])


def _project_humanoid() -> RobotDescription:
    leg = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    arm = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_yaw", "wrist_pitch")
    joints = (tuple(f"r_{j}" for j in leg) + tuple(f"l_{j}" for j in leg)
              + ("chest_yaw", "chest_pitch", "neck_yaw", "neck_pitch")
              + tuple(f"r_{j}" for j in arm) + ("r_gripper",)
              + tuple(f"l_{j}" for j in arm) + ("l_gripper",))
    sole_y_left = (-0.08, 0.06)
    return RobotDescription(
        name="humanoid",
        model_url="package://stable_foot_teleop_models/humanoid/humanoid.sdf",
        package_xml=MODELS_DIR / "package.xml",
        base_body="waist",
        joint_names=joints,
        joint_groups={"legs": tuple(f"{s}_{j}" for s in "rl" for j in leg),
                      "chest": ("chest_yaw", "chest_pitch"),
                      "neck": ("neck_yaw", "neck_pitch"),
                      "arms": tuple(f"{s}_{j}" for s in "rl" for j in arm),
                      "hands": ("r_gripper", "l_gripper")},
        limbs={"right_leg": tuple(f"r_{j}" for j in leg), "left_leg": tuple(f"l_{j}" for j in leg),
               "right_arm": tuple(f"r_{j}" for j in arm), "left_arm": tuple(f"l_{j}" for j in arm),
               "chest": ("chest_yaw", "chest_pitch"), "neck": ("neck_yaw", "neck_pitch")},
        sole_frames={"left": "l_sole", "right": "r_sole"},
        hand_frames={"left": "l_hand", "right": "r_hand"},
        head_frame="head",
        sole_x=(-0.11, 0.135),      # the paper's support polygon, about the ankle
        sole_y={"left": sole_y_left, "right": (-sole_y_left[1], -sole_y_left[0])},
        leg=LegGeometry(hip_y=0.095, hip_z=-0.07, thigh=0.30, shank=0.30, ankle_height=0.105),
        # knees bent, torso upright, hip pitch solved so that the CoM lies above the
        # midpoint of the two sole centres (tests/test_humanoid_model.py)
        half_sitting={"r_hip_pitch": -0.4184, "r_knee": 0.8, "r_ankle_pitch": -0.3816,
                      "l_hip_pitch": -0.4184, "l_knee": 0.8, "l_ankle_pitch": -0.3816,
                      "r_shoulder_pitch": -0.2, "r_shoulder_roll": -0.15, "r_elbow": -0.5,
                      "l_shoulder_pitch": -0.2, "l_shoulder_roll": 0.15, "l_elbow": -0.5},
        waist_height_range=(0.5, 0.78),
        model_height=1.54)


#: The project's own HRP-2-class humanoid.
HUMANOID = _project_humanoid()
