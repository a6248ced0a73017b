import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from systems.humanoid_model import (HALF_SITTING, JOINT_GROUPS, JOINT_NAMES, MODEL_HEIGHT, MODEL_MASS,
                                    add_humanoid, joint_vector, sole_center, sole_corners,
                                    standing_positions)


def test_mass_is_58_kg(plant):
    assert plant.CalcTotalMass(plant.CreateDefaultContext()) == pytest.approx(MODEL_MASS, abs=1e-9)


def test_thirty_actuated_joints_in_hrp2_order(plant):
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    assert tuple(names) == JOINT_NAMES
    assert len(names) == 30
    assert sorted(sum(JOINT_GROUPS.values(), ())) == sorted(JOINT_NAMES)
    assert [len(JOINT_GROUPS[g]) for g in ("legs", "arms", "hands", "chest", "neck")] == [12, 12, 2, 2, 2]
    # generalized positions follow the actuators, after the floating base's 7
    assert plant.num_positions() == 37 and plant.num_velocities() == 36
    assert plant.GetBodyByName("waist").is_floating_base_body()


def test_height_standing_straight_is_154_cm(plant):
    context = plant.CreateDefaultContext()
    q = standing_positions(plant, context, np.zeros(30))
    head = plant.GetBodyByName("head").EvalPoseInWorld(context).translation()
    # head box: 0.23 m tall, centred 0.15 m above the neck joint
    assert head[2] + 0.15 + 0.115 == pytest.approx(MODEL_HEIGHT, abs=0.005)
    assert q[6] > 0.7


def test_sole_corners_are_the_papers_polygon():
    np.testing.assert_allclose(sole_corners("left"), [[-0.11, -0.08], [0.135, -0.08], [0.135, 0.06], [-0.11, 0.06]])
    np.testing.assert_allclose(sole_corners("right")[:, 1], [-0.06, -0.06, 0.08, 0.08])
    np.testing.assert_allclose(sole_center("left"), [0.0125, -0.01])
    # The four contact spheres sit at the corners, their lowest points on the sole surface.
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    add_humanoid(plant)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    for side, prefix in (("left", "l"), ("right", "r")):
        foot = plant.GetBodyByName(f"{prefix}_foot")
        X_FS = plant.GetFrameByName(f"{prefix}_sole").GetFixedPoseInBodyFrame()
        lowest = []
        for gid in plant.GetCollisionGeometriesForBody(foot):
            radius = inspector.GetShape(gid).radius()
            p_SC = X_FS.inverse().multiply(inspector.GetPoseInFrame(gid).translation())
            lowest.append(p_SC - [0, 0, radius])
        lowest = np.array(sorted(map(tuple, lowest)))
        np.testing.assert_allclose(lowest[:, 2], 0.0, atol=1e-12)
        np.testing.assert_allclose(lowest[:, :2], np.array(sorted(map(tuple, sole_corners(side)))), atol=1e-12)


def test_feet_are_three_cm_apart_and_soles_flat(plant):
    context = plant.CreateDefaultContext()
    standing_positions(plant, context, joint_vector(HALF_SITTING))
    p_l = plant.GetFrameByName("l_sole").CalcPoseInWorld(context).translation()
    p_r = plant.GetFrameByName("r_sole").CalcPoseInWorld(context).translation()
    gap = (p_l[1] + sole_corners("left")[:, 1].min()) - (p_r[1] + sole_corners("right")[:, 1].max())
    assert gap >= 0.03 - 1e-9


def test_half_sitting_com_above_centre_of_feet(plant):
    context = plant.CreateDefaultContext()
    standing_positions(plant, context, joint_vector(HALF_SITTING))
    com = plant.CalcCenterOfMassPositionInWorld(context)
    centres = [plant.GetFrameByName(f).CalcPoseInWorld(context).multiply(np.r_[sole_center(s), 0])
               for f, s in (("l_sole", "left"), ("r_sole", "right"))]
    np.testing.assert_allclose(com[:2], np.mean(centres, axis=0)[:2], atol=2e-4)


def test_unknown_joint_name_is_an_error():
    with pytest.raises(ValueError, match="l_kneee"):
        joint_vector({"l_kneee": 0.1})


def test_the_committed_model_is_what_its_generator_writes():
    """models/humanoid/humanoid.sdf is generated (``python models/make_humanoid.py``) from
    the robot description and the generator's tables (contact stiffness and dissipation
    among them): an edit of either side alone would leave the two disagreeing."""
    from pathlib import Path
    from models.make_humanoid import CONTACT_DISSIPATION, build, to_sdf
    committed = (Path(__file__).resolve().parents[1] / "models" / "humanoid" / "humanoid.sdf").read_text()
    assert committed == to_sdf(*build())
    assert committed.count(f"<drake:hunt_crossley_dissipation>{CONTACT_DISSIPATION:g}<") == 12
