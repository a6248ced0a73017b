"""The sole_poses record (systems/sole_poses.py) and the ports that carry it."""
import numpy as np

from diagrams.humanoid_diagram import MakeHumanoidDiagram
from diagrams.scenario import load_scenario
from systems.humanoid_model import SOLE_FRAMES
from systems.sole_poses import SolePoses
from pydrake.math import RollPitchYaw


def test_the_flat_layout_is_left_then_right_position_then_yaw():
    poses = SolePoses(left_position=np.array([1.0, 2.0, 3.0]), left_yaw=4.0,
                      right_position=np.array([5.0, 6.0, 7.0]), right_yaw=8.0)
    np.testing.assert_array_equal(poses.to_vector(), np.arange(1.0, 9.0))
    back = SolePoses.from_vector(poses.to_vector())
    np.testing.assert_array_equal(back.pose("left"), [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(back.pose("right"), [5.0, 6.0, 7.0, 8.0])
    np.testing.assert_array_equal(back.heights(), [3.0, 7.0])
    assert SolePoses.SIZE == 8


def test_the_sensors_sole_poses_are_the_plants_sole_frames():
    scenario = load_scenario("experiment1")
    station = MakeHumanoidDiagram(scenario)
    context = station.diagram.CreateDefaultContext()
    plant_context = station.plant.GetMyContextFromRoot(context)
    poses = SolePoses.from_vector(station.sensors.GetOutputPort("sole_poses").Eval(
        station.sensors.GetMyContextFromRoot(context)))
    for side, frame in SOLE_FRAMES.items():
        X = station.plant.GetFrameByName(frame).CalcPoseInWorld(plant_context)
        np.testing.assert_allclose(poses.position(side), X.translation(), atol=1e-12)
        assert abs(poses.yaw(side) - RollPitchYaw(X.rotation()).yaw_angle()) < 1e-12
    # experiment 1 starts with the right foot lifted: the record tells the soles apart
    assert poses.position("right")[2] > poses.position("left")[2] + 0.01
