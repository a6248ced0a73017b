"""The generated JVRC-1 model (models/jvrc1, written by models/make_jvrc1.py) loads into
Drake the way the project's own humanoid does, has primitive contact geometry with flat
soles, and stands in a half-sitting posture under joint PD."""
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import AddContactMaterial, Box, Capsule, ProximityProperties, Role, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.humanoid_diagram import GROUND_DISSIPATION, GROUND_STIFFNESS
from systems.humanoid_model import prepare_offline_package_map
from models.robot_description import JVRC1

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
MODEL_DIR = MODELS_DIR / "jvrc1"
MODEL_URL = "package://stable_foot_teleop_models/jvrc1/jvrc1.urdf"
TIME_STEP = 0.005            # s, as the scenarios' plant
SOLE_STIFFNESS = 1.0e6       # N/m, the model's sole spheres
LEG = ("HIP_P", "HIP_R", "HIP_Y", "KNEE", "ANKLE_R", "ANKLE_P")
ARM = ("SHOULDER_P", "SHOULDER_R", "SHOULDER_Y", "ELBOW_P", "ELBOW_Y", "WRIST_R", "WRIST_Y")
#: the plant's joint (and actuator) order: right leg, left leg, waist, neck, right arm, left arm
JOINTS = (tuple(f"R_{j}" for j in LEG) + tuple(f"L_{j}" for j in LEG)
          + ("WAIST_Y", "WAIST_P", "WAIST_R", "NECK_Y", "NECK_R", "NECK_P")
          + tuple(f"R_{j}" for j in ARM) + tuple(f"L_{j}" for j in ARM))
#: the sole, measured from the foot mesh by the generator: the plane below the ankle (m)
#: and the polygon in the sole frame
ANKLE_HEIGHT = 0.1077
SOLE_X, SOLE_Y = (-0.0614, 0.1374), (-0.042, 0.042)
#: half-sitting, the robot description's: knees bent, the pelvis upright, soles flat (hip +
#: knee + ankle pitch = 0), hip pitch such that the CoM lies above the midpoint of the two
#: sole centres; arms a little away from the body, elbows bent
HALF_SITTING = JVRC1.half_sitting
#: joint PD gains (kp N m/rad, kd N m s/rad), the scenarios' defaults by group
PD = {"legs": (10000.0, 500.0), "waist": (5000.0, 200.0), "neck": (500.0, 10.0), "arms": (1000.0, 20.0)}


def _group(joint: str) -> str:
    if joint.startswith("WAIST"):
        return "waist"
    if joint.startswith("NECK"):
        return "neck"
    return "legs" if joint[2:] in LEG else "arms"


def _add_jvrc1(plant):
    prepare_offline_package_map()
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_DIR / "package.xml"))
    (instance,) = parser.AddModels(url=MODEL_URL)
    return instance


def _add_ground(plant):
    props = ProximityProperties()
    AddContactMaterial(dissipation=GROUND_DISSIPATION, point_stiffness=GROUND_STIFFNESS, friction=CoulombFriction(1.0, 1.0),
                       properties=props)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform([0, 0, -0.5]), Box(20, 20, 1), "ground", props)


def _build(*, pd: bool):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=TIME_STEP, discrete_contact_approximation="lagged"), builder)
    instance = _add_jvrc1(plant)
    _add_ground(plant)
    if pd:
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(index)
            kp, kd = PD[_group(actuator.joint().name())]
            actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))
    plant.Finalize()
    return builder, plant, scene_graph, instance


def _joint_vector(values: dict) -> np.ndarray:
    return np.array([values.get(name, 0.0) for name in JOINTS])


def _standing(plant, context, joints: np.ndarray, sink: float = 0.0) -> np.ndarray:
    """[quat; p; joints] with the pelvis upright above the midpoint of the ankles and the
    lower sole ``sink`` below the ground."""
    q = np.zeros(plant.num_positions())
    q[0] = 1.0
    q[7:] = joints
    plant.SetPositions(context, q)
    p = [plant.GetFrameByName(f).CalcPoseInWorld(context).translation() for f in ("l_sole", "r_sole")]
    q[4:6] = -0.5 * (p[0][:2] + p[1][:2])
    q[6] = -min(p[0][2], p[1][2]) - sink
    plant.SetPositions(context, q)
    return q


@pytest.fixture(scope="module")
def model():
    builder, plant, scene_graph, _ = _build(pd=False)
    return plant, scene_graph, builder.Build()


def test_loads_with_scene_graph_as_a_discrete_plant(model):
    plant, _, _ = model
    assert plant.time_step() == TIME_STEP
    assert plant.get_discrete_contact_approximation().name == "kLagged"
    (base,) = [plant.get_body(i) for i in plant.GetFloatingBaseBodies()]
    assert base.name() == "PELVIS_S"
    assert plant.num_positions() == 7 + 32 and plant.num_velocities() == 6 + 32
    assert plant.CalcTotalMass(plant.CreateDefaultContext()) == pytest.approx(62.4, abs=1e-9)
    # one actuator per non-finger joint, in the order of the generalized positions
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    assert tuple(a.joint().name() for a in actuators) == JOINTS
    assert [a.joint().position_start() for a in actuators] == list(range(7, 7 + 32))
    for a in actuators:
        name = a.joint().name()
        low, high = {"legs": (150, 300), "waist": (50, 100), "neck": (50, 100), "arms": (50, 100)}[_group(name)]
        assert low <= a.effort_limit() <= high, name
        assert 3.0 < a.joint().velocity_upper_limits()[0] < 16.0, name
    # the fingers (mimic joints in the package's URDF) are welded
    for finger in ("UTHUMB", "LTHUMB", "UINDEX", "LINDEX", "ULITTLE", "LLITTLE"):
        for side in "RL":
            assert plant.GetJointByName(f"{side}_{finger}").type_name() == "weld"
    for frame in ("l_sole", "r_sole", "l_palm", "r_palm", "head", "rfsensor", "lfsensor", "gsensor"):
        assert plant.HasFrameNamed(frame), frame


def test_collision_geometry_is_primitive_and_visuals_are_obj_meshes(model):
    plant, scene_graph, _ = model
    inspector = scene_graph.model_inspector()
    proximity = inspector.GetAllGeometryIds(Role.kProximity)
    shapes = {inspector.GetName(g): inspector.GetShape(g) for g in proximity}
    assert shapes and all(isinstance(s, (Sphere, Box, Capsule)) for s in shapes.values()), \
        {n: type(s).__name__ for n, s in shapes.items()}
    assert sum(isinstance(s, Sphere) for s in shapes.values()) == 8
    visuals = inspector.GetAllGeometryIds(Role.kIllustration)
    assert len(visuals) == 35
    for g in visuals:
        path = Path(inspector.GetShape(g).source().path())
        assert path.suffix == ".obj" and path.exists(), path
        assert path.with_suffix(".mtl").exists()
    assert (MODEL_DIR / "LICENSE").read_text().count("Redistribution and use in source and binary forms") == 1


def test_sole_contacts_lie_on_the_sole_plane_at_its_corners(model):
    plant, scene_graph, _ = model
    inspector = scene_graph.model_inspector()
    corners = sorted((x, y) for x in SOLE_X for y in SOLE_Y)
    for side in "lr":
        foot = plant.GetBodyByName(f"{side.upper()}_ANKLE_P_S")
        sole = plant.GetFrameByName(f"{side}_sole")
        X_FS = sole.GetFixedPoseInBodyFrame()
        assert sole.body().index() == foot.index()
        # directly below the ankle axes (which meet at the foot link's origin), z up, x forward
        np.testing.assert_allclose(X_FS.translation(), [0, 0, -ANKLE_HEIGHT], atol=1e-12)
        np.testing.assert_allclose(X_FS.rotation().matrix(), np.eye(3), atol=1e-12)
        context = plant.CreateDefaultContext()
        for joint in (f"{side.upper()}_ANKLE_P", f"{side.upper()}_ANKLE_R"):
            p_FJ = plant.GetJointByName(joint).frame_on_child().CalcPose(context, foot.body_frame()).translation()
            np.testing.assert_allclose(p_FJ, 0.0, atol=1e-9)
        lowest = []
        for g in plant.GetCollisionGeometriesForBody(foot):
            shape = inspector.GetShape(g)
            X_SG = X_FS.inverse() @ inspector.GetPoseInFrame(g)
            if isinstance(shape, Sphere):
                assert inspector.GetName(g).startswith(f"jvrc1::{side}_sole_contact_")
                lowest.append(X_SG.translation() - [0, 0, shape.radius()])
            else:   # the foot box, above the sole plane
                assert X_SG.translation()[2] - shape.height() / 2 > 0.004
        lowest = np.array(sorted(map(tuple, lowest)))
        assert len(lowest) == 4
        np.testing.assert_allclose(lowest[:, 2], 0.0, atol=1e-3)
        np.testing.assert_allclose(lowest[:, :2], corners, atol=1e-9)


def test_half_sitting_com_above_the_centre_of_the_feet(model):
    plant, _, _ = model
    context = plant.CreateDefaultContext()
    _standing(plant, context, _joint_vector(HALF_SITTING))
    com = plant.CalcCenterOfMassPositionInWorld(context)
    centre = np.r_[np.mean(SOLE_X), np.mean(SOLE_Y), 0.0]
    centres = [plant.GetFrameByName(f).CalcPoseInWorld(context).multiply(centre) for f in ("l_sole", "r_sole")]
    np.testing.assert_allclose(com[:2], np.mean(centres, axis=0)[:2], atol=5e-4)
    for f in ("l_sole", "r_sole"):   # soles flat
        np.testing.assert_allclose(plant.GetFrameByName(f).CalcPoseInWorld(context).rotation().matrix(),
                                   np.eye(3), atol=1e-9)


def test_no_self_collision_between_neighbouring_links(model):
    """In the air, standing straight, half-sitting or with the knees fully bent, no two of
    the robot's collision geometries touch (a leg's links are in one filter group)."""
    plant, _, diagram = model
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    knee_max = plant.GetJointByName("L_KNEE").position_upper_limits()[0]
    for joints in ({}, HALF_SITTING, {"R_KNEE": knee_max, "L_KNEE": knee_max, "R_HIP_P": -1.5, "L_HIP_P": -1.5}):
        q = _standing(plant, plant_context, _joint_vector(joints))
        q[6] += 1.0
        plant.SetPositions(plant_context, q)
        query = plant.get_geometry_query_input_port().Eval(plant_context)
        assert query.ComputePointPairPenetration() == [], joints


def test_stands_in_half_sitting_under_joint_pd():
    builder, plant, _, instance = _build(pd=True)
    joints = _joint_vector(HALF_SITTING)
    desired = builder.AddSystem(ConstantVectorSource(np.r_[joints, np.zeros(len(joints))]))
    builder.Connect(desired.get_output_port(), plant.get_desired_state_input_port(instance))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    mass = plant.CalcTotalMass(context)
    weight = mass * -plant.gravity_field().gravity_vector()[2]
    # start on the static deflection of the eight sole contacts (series stiffness k/2 each)
    sink = weight / (8 * (1 / (1 / GROUND_STIFFNESS + 1 / SOLE_STIFFNESS)))
    q0 = _standing(plant, context, joints, sink=sink)
    simulator.Initialize()
    simulator.AdvanceTo(2.0)

    q = plant.GetPositions(context)
    assert np.all(np.isfinite(q))
    assert np.linalg.norm(q[4:6] - q0[4:6]) < 0.005          # the floating base drifts < 5 mm
    assert abs(q[6] - q0[6]) < 0.01
    contact = plant.get_contact_results_output_port().Eval(context)
    feet = {plant.GetBodyByName(n).index(): n[0] for n in ("L_ANKLE_P_S", "R_ANKLE_P_S")}
    fz = {"L": 0.0, "R": 0.0}
    for i in range(contact.num_point_pair_contacts()):
        info = contact.point_pair_contact_info(i)
        a, b = info.bodyA_index(), info.bodyB_index()
        assert (a in feet) != (b in feet), "only the feet touch, and only the ground"
        f = info.contact_force()[2]
        fz[feet[b] if b in feet else feet[a]] += f if b in feet else -f
    assert contact.num_point_pair_contacts() == 8             # the eight sole spheres, nothing else
    assert sum(fz.values()) == pytest.approx(weight, rel=0.02)
    assert min(fz.values()) > 0.3 * weight                    # both feet carry load


def test_every_contact_geometry_has_the_generators_dissipation_and_the_ground_the_same():
    """JVRC-1's soles and limbs are damped as the project model's and the ground are
    (restitution 0.1 at a 1 m/s touchdown): the committed URDF carries the generator's
    ``HUNT_CROSSLEY_DISSIPATION`` on every collision geometry."""
    import xml.etree.ElementTree as ET
    from models.make_humanoid import CONTACT_DISSIPATION
    from models.make_jvrc1 import HUNT_CROSSLEY_DISSIPATION
    root = ET.parse(MODEL_DIR / "jvrc1.urdf").getroot()
    collisions = root.findall(".//collision")
    values = [float(e.get("value")) for e in root.iter() if e.tag.endswith("hunt_crossley_dissipation")]
    assert collisions and len(values) == len(collisions)
    assert set(values) == {HUNT_CROSSLEY_DISSIPATION} == {CONTACT_DISSIPATION} == {GROUND_DISSIPATION}
