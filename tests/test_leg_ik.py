import numpy as np
import pytest
from pydrake.math import RollPitchYaw

from systems.balance.leg_ik import hip_point, leg_ik


@pytest.mark.parametrize("seed", range(5))
def test_ik_inverts_forward_kinematics(plant, seed):
    rng = np.random.default_rng(seed)
    context = plant.CreateDefaultContext()
    q = np.zeros(plant.num_positions())
    q[:4] = RollPitchYaw(*rng.uniform(-0.2, 0.2, 3)).ToQuaternion().wxyz()
    q[4:7] = rng.uniform(-0.1, 0.1, 3)
    legs = rng.uniform(-0.3, 0.3, 12)
    legs[[3, 9]] = rng.uniform(0.2, 1.5, 2)
    q[7:19] = legs
    plant.SetPositions(context, q)
    X_WB = plant.GetBodyByName("waist").EvalPoseInWorld(context)
    for side, frame, sl in (("right", "r_sole", slice(7, 13)), ("left", "l_sole", slice(13, 19))):
        X_WS = plant.GetFrameByName(frame).CalcPoseInWorld(context)
        sol = leg_ik(side, X_WB.translation(), X_WB.rotation().matrix(), X_WS.translation(),
                     X_WS.rotation().matrix())
        np.testing.assert_allclose(sol, q[sl], atol=1e-9)


def test_out_of_reach_stretches_the_knee():
    sol = leg_ik("left", np.array([0, 0.095, 1.0]), np.eye(3), np.array([0, 0.095, 0]), np.eye(3))
    assert sol[3] == 0.0 and np.all(np.isfinite(sol))


def test_rot_z():
    from systems.balance.leg_ik import rot_z
    np.testing.assert_allclose(rot_z(0.3)[:2, :2], [[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    np.testing.assert_allclose(rot_z(0.3)[2], [0.0, 0.0, 1.0])


def test_hip_point_is_where_the_hip_axes_meet(plant):
    """hip_point of a tilted waist is the origin of the model's hip yaw link and of its
    thigh (the hip's three axes intersect there)."""
    context = plant.CreateDefaultContext()
    q = np.zeros(plant.num_positions())
    q[:4] = RollPitchYaw(0.1, -0.15, 0.3).ToQuaternion().wxyz()
    q[4:7] = [0.02, -0.03, 0.7]
    q[7:19] = np.linspace(-0.3, 0.3, 12)
    plant.SetPositions(context, q)
    X_WB = plant.GetBodyByName("waist").EvalPoseInWorld(context)
    for side, p in (("left", "l"), ("right", "r")):
        hip = hip_point(side, X_WB.translation(), X_WB.rotation().matrix())
        for link in (f"{p}_hip_yaw_link", f"{p}_thigh"):
            p_WL = plant.GetBodyByName(link).EvalPoseInWorld(context).translation()
            np.testing.assert_allclose(hip, p_WL, atol=1e-12)
