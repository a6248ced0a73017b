"""What the controllers know of a humanoid, in one object: :class:`RobotDescription`.

A description names the model (its URL in the models' package), its floating base, its
actuated joints in the plant's order (the generalized positions after the floating
base), the joint groups that share PD gains, the limb chains (root to tip, any length),
the sole, hand and head frames, each sole's support polygon in its sole frame, what each
leg joint does (``leg_roles``), the leg geometry the closed-form leg IK uses (if the legs
have one), the box a hand keeps out of, the half-sitting posture and the stance ranges a
scenario may ask for. Mass and joint limits are not here: they are read from the plant,
and so is the geometry of legs without a closed form (``systems/balance/leg_solver.py``).

:data:`HUMANOID` is the project's own HRP-2-class model (``models/humanoid``); its
generator, ``models/make_humanoid.py``, writes the SDF from the same numbers.
:data:`JVRC1` is AIST's JVRC-1 (``models/jvrc1``, written by ``models/make_jvrc1.py``),
whose legs have offset knees and ankles and so no :class:`LegGeometry`: its legs are
solved numerically (``systems/balance/numeric_leg_ik.py``, which reads the chain from the plant).
:data:`ROBOTS` names them; :func:`robot_description` looks one up by name.
"""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MODELS_DIR = Path(__file__).resolve().parent
SIDES = ("left", "right")
#: What each joint of a leg does, root to tip: the closed-form leg IK's joint order.
KAJITA_LEG_ROLES = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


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
    leg_roles: tuple = KAJITA_LEG_ROLES  #: what each leg joint does, in the leg's order (both legs)
    leg: LegGeometry | None = None      #: the closed form's leg, None if the legs have none
    #: the box, [x_min, x_max], [y_min, y_max], [z_min, z_max] (m) in the base body's frame,
    #: of the torso, chest and legs that a hand keeps out of; None if not known
    body_box: tuple | None = None
    half_sitting: dict = field(default_factory=dict)   #: joint -> rad (others 0)
    waist_height_range: tuple = (0.5, 0.78)            #: open range a stance may ask for
    #: a scenario's default stance (``diagrams/scenario.py``'s Stance, unset fields): the
    #: soles at y = +-stance_foot_y (m, below the hips) and the base origin
    #: ``stance_waist_height`` (m) above the ground, the half-sitting's
    stance_foot_y: float = 0.095
    stance_waist_height: float = 0.7275
    model_height: float = 0.0           #: standing straight, all joints zero

    def __hash__(self) -> int:
        # the dict fields do not hash; equal descriptions have equal names and models
        return hash((self.name, self.model_url))

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def num_positions(self) -> int:
        """Generalized positions: the floating base's quaternion and position, then the joints."""
        return 7 + self.num_joints

    def leg_index(self, role: str) -> int:
        """Where the joint doing ``role`` (a ``leg_roles`` entry, e.g. ``"ankle_pitch"``) is in each leg."""
        try:
            return self.leg_roles.index(role)
        except ValueError:
            raise ValueError(f"{self.name}: no leg joint does {role!r}; "
                             f"the legs' joints do {', '.join(self.leg_roles)}") from None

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
        body_box=((-0.14, 0.14), (-0.17, 0.17), (-0.85, 0.55)),
        # knees bent, torso upright, hip pitch solved so that the CoM lies above the
        # midpoint of the two sole centres (tests/test_humanoid_model.py)
        half_sitting={"r_hip_pitch": -0.4184, "r_knee": 0.8, "r_ankle_pitch": -0.3816,
                      "l_hip_pitch": -0.4184, "l_knee": 0.8, "l_ankle_pitch": -0.3816,
                      "r_shoulder_pitch": -0.2, "r_shoulder_roll": -0.15, "r_elbow": -0.5,
                      "l_shoulder_pitch": -0.2, "l_shoulder_roll": 0.15, "l_elbow": -0.5},
        waist_height_range=(0.5, 0.78),
        stance_foot_y=0.095,
        stance_waist_height=0.7275,
        model_height=1.54)


#: The project's own HRP-2-class humanoid.
HUMANOID = _project_humanoid()


def _jvrc1() -> RobotDescription:
    leg = ("HIP_P", "HIP_R", "HIP_Y", "KNEE", "ANKLE_R", "ANKLE_P")
    arm = ("SHOULDER_P", "SHOULDER_R", "SHOULDER_Y", "ELBOW_P", "ELBOW_Y", "WRIST_R", "WRIST_Y")
    waist, neck = ("WAIST_Y", "WAIST_P", "WAIST_R"), ("NECK_Y", "NECK_R", "NECK_P")
    legs = {s: tuple(f"{s}_{j}" for j in leg) for s in "RL"}
    arms = {s: tuple(f"{s}_{j}" for j in arm) for s in "RL"}
    sole_y = (-0.042, 0.042)
    return RobotDescription(
        name="jvrc1",
        model_url="package://stable_foot_teleop_models/jvrc1/jvrc1.urdf",
        package_xml=MODELS_DIR / "package.xml",
        base_body="PELVIS_S",
        # the plant's order: right leg, left leg, waist, neck, right arm, left arm
        joint_names=legs["R"] + legs["L"] + waist + neck + arms["R"] + arms["L"],
        # the scenarios' gain groups: the waist is the "chest"; the fingers are welded,
        # so "hands" is empty (kept so that a scenario's pd_gains map fits both robots)
        joint_groups={"legs": legs["R"] + legs["L"], "chest": waist, "neck": neck,
                      "arms": arms["R"] + arms["L"], "hands": ()},
        limbs={"right_leg": legs["R"], "left_leg": legs["L"], "right_arm": arms["R"], "left_arm": arms["L"],
               "chest": waist, "neck": neck},
        sole_frames={"left": "l_sole", "right": "r_sole"},
        hand_frames={"left": "l_palm", "right": "r_palm"},
        head_frame="head",            # a frame on NECK_P_S (not a body)
        sole_x=(-0.0614, 0.1374),     # measured from the foot mesh by the generator, about the ankle
        sole_y={"left": sole_y, "right": (-sole_y[1], -sole_y[0])},
        leg_roles=("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_roll", "ankle_pitch"),
        # measured from the visual meshes at half-sitting, in the PELVIS_S frame: x, y the
        # pelvis and torso (PELVIS_S, WAIST_Y_S, WAIST_R_S: x -0.108..0.114, y +-0.177),
        # z from the soles (-0.819) to the top of the torso (0.567); the knees (x up to
        # 0.18 in half-sitting) are outside in x, as the project model's are
        body_box=((-0.11, 0.12), (-0.18, 0.18), (-0.82, 0.57)),
        # knees bent, pelvis upright, soles flat (hip + knee + ankle pitch = 0), hip pitch
        # such that the CoM lies above the midpoint of the two sole centres (pelvis 0.819 m
        # above the soles); arms a little away from the body, elbows bent
        half_sitting={"R_HIP_P": -0.3511, "R_KNEE": 0.8, "R_ANKLE_P": -0.4489,
                      "L_HIP_P": -0.3511, "L_KNEE": 0.8, "L_ANKLE_P": -0.4489,
                      "R_SHOULDER_R": -0.2, "R_ELBOW_P": -0.5, "L_SHOULDER_R": 0.2, "L_ELBOW_P": -0.5},
        # pelvis origin above the ground: straight legs put it 0.8537 m above the soles;
        # the lower end is the project model's 0.5 m scaled by the leg lengths
        waist_height_range=(0.55, 0.85),
        # the hips' lateral offset (the HIP_P joints at y = +-0.096 in PELVIS_S) and the
        # half-sitting's pelvis height above the soles
        stance_foot_y=0.096,
        stance_waist_height=0.819,
        model_height=1.71)


#: AIST's JVRC-1 (models/jvrc1).
JVRC1 = _jvrc1()

#: The descriptions by name.
ROBOTS = {"humanoid": HUMANOID, "jvrc1": JVRC1}


def robot_description(name: str) -> RobotDescription:
    """The description named ``name`` (a key of :data:`ROBOTS`); ValueError for another name."""
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise ValueError(f"robot: {name!r} is not allowed; must be one of {', '.join(ROBOTS)}") from None
