"""Writes ``models/humanoid/humanoid.sdf``: an HRP-2-class humanoid of our own.

HRP-2's own model is not public; this one follows its published numbers
(154 cm standing straight, 58 kg, 30 actuated joints: legs 6+6, arms 6+6,
hands 1+1, chest 2, neck 2, a floating waist) and the paper's support
polygon. Geometry is primitive (boxes, cylinders, spheres) so nothing is
downloaded or meshed at run time. Contact geometry: four spheres at each sole's
corners and a capsule along each thigh and shank (the stabilizer's crossover step
crosses the legs, which must not pass through each other). Run ``python models/make_humanoid.py``
after editing the tables below; the generated file is committed.

Frames (SDFormat ``<frame>``): ``waist``/``chest``/``head`` are links;
``l_sole``/``r_sole`` lie on the sole surface directly below each ankle axis
(x forward, z up); ``l_hand``/``r_hand`` sit at the palm centre.
Joint axes at zero angle: yaw about z, roll about x, pitch about y
(positive pitch of the hip moves the knee backward; a bent knee is positive).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

if __package__ in (None, ""):      # run as a script: python models/make_humanoid.py
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from models.robot_description import HUMANOID  # noqa: E402  the numbers the controllers know

HIP_Y = HUMANOID.leg.hip_y                  # m, lateral hip offset: leaves a 3 cm gap between soles
HIP_Z = HUMANOID.leg.hip_z                  # m, hip point below the waist origin
THIGH = HUMANOID.leg.thigh                  # m
SHANK = HUMANOID.leg.shank                  # m
ANKLE_HEIGHT = HUMANOID.leg.ankle_height    # m, ankle axis above the sole surface
SOLE_X = HUMANOID.sole_x                    # m, about the ankle (paper's support polygon)
SOLE_Y = HUMANOID.sole_y                    # m, about each ankle
CONTACT_SPHERE_RADIUS = 0.004  # m
#: s/m, Hunt-Crossley dissipation of every contact geometry (soles and limbs). A rubber
#: sole on a floor barely rebounds: 10 s/m gives a restitution of 0.1 at a 1 m/s
#: touchdown and 0.4 at 0.2 m/s. Much higher values make a sole that unloads faster than
#: 1/d m/s read 0 N while it still touches the ground.
CONTACT_DISSIPATION = 10.0
CHEST_Z = 0.10         # m, chest joints above the waist origin
SHOULDER = (0.0, 0.21, 0.32)   # m, shoulder point in the chest frame (left)
NECK_Z = 0.40          # m, neck joints above the chest joints
UPPER_ARM = 0.25
FOREARM = 0.25


@dataclass
class Link:
    name: str
    mass: float
    box: tuple[float, float, float]       # size, m (inertia and visual)
    box_center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    color: str = "0.8 0.8 0.85 1"
    extra: list[str] = field(default_factory=list)


@dataclass
class Joint:
    name: str
    parent: str
    child: str
    axis: tuple[float, float, float]
    origin: tuple[float, float, float]    # in the parent link frame, m
    lower: float
    upper: float
    effort: float                          # N m
    velocity: float = 6.0                  # rad/s


def _fmt(v):
    return " ".join(f"{x:.6g}" for x in v)


def _box_inertia(m, s):
    x, y, z = s
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def _proximity(stiffness: str, mu: float) -> str:
    """Drake's point-contact properties: stiffness (N/m), Hunt-Crossley dissipation
    ``CONTACT_DISSIPATION``, friction ``mu`` (static = dynamic)."""
    return f"""
        <drake:proximity_properties>
          <drake:point_contact_stiffness>{stiffness}</drake:point_contact_stiffness>
          <drake:hunt_crossley_dissipation>{CONTACT_DISSIPATION:g}</drake:hunt_crossley_dissipation>
          <drake:mu_dynamic>{mu}</drake:mu_dynamic>
          <drake:mu_static>{mu}</drake:mu_static>
        </drake:proximity_properties>"""


def _sole_spheres(side: int) -> list[str]:
    ys = SOLE_Y["left" if side > 0 else "right"]
    out = []
    r = CONTACT_SPHERE_RADIUS
    for i, x in enumerate(SOLE_X):
        for j, y in enumerate(ys):
            out.append(f"""
      <collision name="sole_contact_{i}{j}">
        <pose>{_fmt((x, y, -ANKLE_HEIGHT + r, 0, 0, 0))}</pose>
        <geometry><sphere><radius>{r}</radius></sphere></geometry>{_proximity("1.0e6", 1.0)}
      </collision>""")
    return out


#: m, radii of the legs' collision capsules (thigh, shank): half their boxes' widths
THIGH_RADIUS = 0.055
SHANK_RADIUS = 0.045


def _leg_capsule(name: str, length: float, radius: float) -> list[str]:
    """A collision capsule from the link's origin down to ``length`` below it, so that the
    two legs cannot pass through each other (a crossover step brings the knees close)."""
    return [f"""
      <collision name="{name}_collision">
        <pose>{_fmt((0, 0, -length / 2, 0, 0, 0))}</pose>
        <geometry><capsule><radius>{radius}</radius><length>{length - 2 * radius}</length></capsule></geometry>{
            _proximity("1.0e5", 0.3)}
      </collision>"""]


def build() -> tuple[list[Link], list[Joint], list[str]]:
    links: list[Link] = [Link("waist", 10.0, (0.20, 0.30, 0.15), color="0.3 0.3 0.35 1")]
    joints: list[Joint] = []
    frames: list[str] = []
    # HRP-2's joint order: right leg, left leg, chest, neck, right arm, left arm.
    for p, s in (("r", -1), ("l", 1)):
        _add_leg(links, joints, frames, p, s)
    links += [
        Link("chest_yaw_link", 0.8, (0.10, 0.10, 0.06), (0, 0, 0.03)),
        Link("chest", 16.9, (0.25, 0.35, 0.35), (-0.02, 0, 0.18)),
        Link("neck_yaw_link", 0.3, (0.05, 0.05, 0.04), (0, 0, 0.02)),
        Link("head", 3.0, (0.18, 0.16, 0.23), (0, 0, 0.15), color="0.9 0.9 0.95 1"),
    ]
    joints += [
        Joint("chest_yaw", "waist", "chest_yaw_link", (0, 0, 1), (0, 0, CHEST_Z), -0.8, 0.8, 200),
        Joint("chest_pitch", "chest_yaw_link", "chest", (0, 1, 0), (0, 0, 0), -0.1, 0.9, 200),
        Joint("neck_yaw", "chest", "neck_yaw_link", (0, 0, 1), (0, 0, NECK_Z), -0.8, 0.8, 20),
        Joint("neck_pitch", "neck_yaw_link", "head", (0, 1, 0), (0, 0, 0), -0.4, 0.8, 20),
    ]
    for p, s in (("r", -1), ("l", 1)):
        _add_arm(links, joints, frames, p, s)
    return links, joints, frames


def _add_leg(links, joints, frames, p, s):
    ys = SOLE_Y["left" if s > 0 else "right"]
    sole_center = ((SOLE_X[0] + SOLE_X[1]) / 2, (ys[0] + ys[1]) / 2)
    sole_size = (SOLE_X[1] - SOLE_X[0], ys[1] - ys[0])
    foot_h = 0.08
    links += [
        Link(f"{p}_hip_yaw_link", 0.5, (0.08, 0.08, 0.06), (0, 0, 0.03)),
        Link(f"{p}_hip_roll_link", 0.5, (0.08, 0.08, 0.08)),
        Link(f"{p}_thigh", 4.5, (0.11, 0.11, THIGH), (0, 0, -THIGH / 2),
             extra=_leg_capsule(f"{p}_thigh", THIGH, THIGH_RADIUS)),
        Link(f"{p}_shank", 2.5, (0.09, 0.09, SHANK), (0, 0, -SHANK / 2),
             extra=_leg_capsule(f"{p}_shank", SHANK, SHANK_RADIUS)),
        Link(f"{p}_ankle_link", 0.3, (0.06, 0.06, 0.06)),
        Link(f"{p}_foot", 1.2, (sole_size[0], sole_size[1], foot_h),
             (sole_center[0], sole_center[1], -ANKLE_HEIGHT + foot_h / 2),
             color="0.25 0.25 0.3 1", extra=_sole_spheres(s)),
    ]
    roll_lo, roll_hi = (-0.35, 0.6) if s > 0 else (-0.6, 0.35)
    joints += [
        Joint(f"{p}_hip_yaw", "waist", f"{p}_hip_yaw_link", (0, 0, 1), (0, s * HIP_Y, HIP_Z), -0.8, 0.8, 300),
        Joint(f"{p}_hip_roll", f"{p}_hip_yaw_link", f"{p}_hip_roll_link", (1, 0, 0), (0, 0, 0), roll_lo, roll_hi, 300),
        Joint(f"{p}_hip_pitch", f"{p}_hip_roll_link", f"{p}_thigh", (0, 1, 0), (0, 0, 0), -2.0, 0.6, 300),
        Joint(f"{p}_knee", f"{p}_thigh", f"{p}_shank", (0, 1, 0), (0, 0, -THIGH), 0.0, 2.4, 300),
        Joint(f"{p}_ankle_pitch", f"{p}_shank", f"{p}_ankle_link", (0, 1, 0), (0, 0, -SHANK), -1.2, 0.7, 300),
        Joint(f"{p}_ankle_roll", f"{p}_ankle_link", f"{p}_foot", (1, 0, 0), (0, 0, 0), -0.6, 0.6, 300),
    ]
    frames.append(f'  <frame name="{p}_sole" attached_to="{p}_foot"><pose>0 0 {-ANKLE_HEIGHT} 0 0 0</pose></frame>')


def _add_arm(links, joints, frames, p, s):
    sh = (SHOULDER[0], s * SHOULDER[1], SHOULDER[2])
    links += [
        Link(f"{p}_shoulder_pitch_link", 0.4, (0.08, 0.08, 0.08)),
        Link(f"{p}_shoulder_roll_link", 0.3, (0.06, 0.06, 0.06)),
        Link(f"{p}_upper_arm", 1.5, (0.08, 0.08, UPPER_ARM), (0, 0, -UPPER_ARM / 2)),
        Link(f"{p}_forearm", 1.0, (0.07, 0.07, FOREARM), (0, 0, -FOREARM / 2)),
        Link(f"{p}_wrist_link", 0.3, (0.05, 0.05, 0.04)),
        Link(f"{p}_palm", 0.4, (0.05, 0.08, 0.10), (0, 0, -0.06)),
        Link(f"{p}_finger", 0.1, (0.02, 0.06, 0.06), (0.03, 0, -0.03)),
    ]
    sr_lo, sr_hi = (-0.2, 1.6) if s > 0 else (-1.6, 0.2)
    joints += [
        Joint(f"{p}_shoulder_pitch", "chest", f"{p}_shoulder_pitch_link", (0, 1, 0), sh, -3.0, 1.0, 60),
        Joint(f"{p}_shoulder_roll", f"{p}_shoulder_pitch_link", f"{p}_shoulder_roll_link", (1, 0, 0), (0, 0, 0), sr_lo, sr_hi, 60),
        Joint(f"{p}_shoulder_yaw", f"{p}_shoulder_roll_link", f"{p}_upper_arm", (0, 0, 1), (0, 0, 0), -1.6, 1.6, 60),
        Joint(f"{p}_elbow", f"{p}_upper_arm", f"{p}_forearm", (0, 1, 0), (0, 0, -UPPER_ARM), -2.4, 0.0, 60),
        Joint(f"{p}_wrist_yaw", f"{p}_forearm", f"{p}_wrist_link", (0, 0, 1), (0, 0, -FOREARM), -1.6, 1.6, 30),
        Joint(f"{p}_wrist_pitch", f"{p}_wrist_link", f"{p}_palm", (0, 1, 0), (0, 0, 0), -1.4, 1.4, 30),
        Joint(f"{p}_gripper", f"{p}_palm", f"{p}_finger", (0, 1, 0), (0, 0, -0.06), -0.3, 0.8, 10),
    ]
    frames.append(f'  <frame name="{p}_hand" attached_to="{p}_palm"><pose>0 0 -0.10 0 0 0</pose></frame>')


def to_sdf(links, joints, frames) -> str:
    # Link poses in the model frame at zero configuration, from the joint origins.
    parent_of = {j.child: j for j in joints}
    pose: dict[str, tuple[float, float, float]] = {}

    def link_pose(name):
        if name not in pose:
            if name not in parent_of:
                pose[name] = (0.0, 0.0, 0.0)
            else:
                j = parent_of[name]
                pp = link_pose(j.parent)
                pose[name] = tuple(a + b for a, b in zip(pp, j.origin))
        return pose[name]

    out = ['<?xml version="1.0"?>',
           '<!-- Generated by models/make_humanoid.py; edit that file, not this one. -->',
           '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">',
           '<model name="humanoid">']
    for ln in links:
        ixx, iyy, izz = _box_inertia(ln.mass, ln.box)
        c = ln.box_center
        out.append(f"""  <link name="{ln.name}">
    <pose>{_fmt(link_pose(ln.name) + (0, 0, 0))}</pose>
    <inertial>
      <pose>{_fmt(c + (0, 0, 0))}</pose>
      <mass>{ln.mass}</mass>
      <inertia><ixx>{ixx:.6g}</ixx><iyy>{iyy:.6g}</iyy><izz>{izz:.6g}</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>
    </inertial>
    <visual name="{ln.name}_visual">
      <pose>{_fmt(c + (0, 0, 0))}</pose>
      <geometry><box><size>{_fmt(ln.box)}</size></box></geometry>
      <material><diffuse>{ln.color}</diffuse></material>
    </visual>{''.join(ln.extra)}
  </link>""")
    for j in joints:
        out.append(f"""  <joint name="{j.name}" type="revolute">
    <parent>{j.parent}</parent>
    <child>{j.child}</child>
    <axis>
      <xyz expressed_in="__model__">{_fmt(j.axis)}</xyz>
      <limit><lower>{j.lower}</lower><upper>{j.upper}</upper><effort>{j.effort}</effort><velocity>{j.velocity}</velocity></limit>
    </axis>
  </joint>""")
    out += frames
    out += ['</model>', '</sdf>', '']
    return "\n".join(out)


def main():
    path = Path(__file__).parent / "humanoid" / "humanoid.sdf"
    path.write_text(to_sdf(*build()))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
