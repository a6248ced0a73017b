"""The robot description (models/robot_description.py) against the model it describes."""
import numpy as np
import pytest

from models.robot_description import HUMANOID
from systems.humanoid_model import joint_position_limits, make_reference_plant


@pytest.fixture(scope="module")
def plant():
    return make_reference_plant()


def test_the_joint_order_is_the_plants_position_order(plant):
    for i, name in enumerate(HUMANOID.joint_names):
        assert plant.GetJointByName(name).position_start() == 7 + i, name
    assert plant.num_positions() == 7 + HUMANOID.num_joints


def test_every_joint_is_in_exactly_one_gain_group():
    grouped = [j for joints in HUMANOID.joint_groups.values() for j in joints]
    assert sorted(grouped) == sorted(HUMANOID.joint_names)


def test_each_limb_is_a_kinematic_chain_root_to_tip(plant):
    for limb, joints in HUMANOID.limbs.items():
        HUMANOID.limb_slice(limb)   # contiguous in the joint order
        for parent, child in zip(joints, joints[1:]):
            assert (plant.GetJointByName(child).parent_body().index()
                    == plant.GetJointByName(parent).child_body().index()), (limb, parent, child)


def test_the_sole_polygons_are_counter_clockwise_around_the_ankle_and_mirrored():
    for side in ("left", "right"):
        c = HUMANOID.sole_corners(side)
        area = 0.5 * np.sum(c[:, 0] * np.roll(c[:, 1], -1) - np.roll(c[:, 0], -1) * c[:, 1])
        assert area > 0
        x, y = HUMANOID.sole_x, HUMANOID.sole_y[side]
        assert x[0] < 0 < x[1] and y[0] < 0 < y[1]    # the ankle inside its sole
    np.testing.assert_allclose(HUMANOID.sole_y["right"], [-HUMANOID.sole_y["left"][1], -HUMANOID.sole_y["left"][0]])


def test_the_frames_and_the_leg_geometry_are_the_models(plant):
    context = plant.CreateDefaultContext()
    for side in ("left", "right"):
        X_BS = plant.GetFrameByName(HUMANOID.sole_frames[side]).CalcPose(
            context, plant.GetBodyByName(HUMANOID.base_body).body_frame())
        leg = HUMANOID.leg
        sign = 1.0 if side == "left" else -1.0
        np.testing.assert_allclose(X_BS.translation(),
                                   [0.0, sign * leg.hip_y, leg.hip_z - leg.thigh - leg.shank - leg.ankle_height],
                                   atol=1e-12)
        assert plant.HasFrameNamed(HUMANOID.hand_frames[side])
    assert plant.HasBodyNamed(HUMANOID.head_frame) or plant.HasFrameNamed(HUMANOID.head_frame)


def test_half_sitting_is_within_the_joint_limits(plant):
    lower, upper = joint_position_limits(plant)
    q = HUMANOID.joint_vector(HUMANOID.half_sitting)
    assert np.all(lower <= q) and np.all(q <= upper)
    with pytest.raises(ValueError, match="unknown joint name.*allowed: r_hip_yaw"):
        HUMANOID.joint_vector({"r_kne": 0.3})
