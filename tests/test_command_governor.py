"""The command governor's walls, on plain poses integrated tick by tick (no diagram)."""
import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from systems.supervision.command_governor import (BODY_BOX, SLICE, CommandGovernor, GovernorInputs, GovernorLimit,
                                      GovernorLimits, box_distance, wall_scale)
from systems.humanoid_model import sole_corners

DT = 0.005
SHOULDERS = {"right": np.array([0.0, -0.21, 0.42]), "left": np.array([0.0, 0.21, 0.42])}


def governor(**changes) -> CommandGovernor:
    limits = GovernorLimits(**changes)
    return CommandGovernor(limits, SHOULDERS, {s: sole_corners(s) for s in ("left", "right")}, DT)


def standing(**changes) -> GovernorInputs:
    """Half-sitting: waist 0.73 m up, soles at y = +-0.095, ZMP between them."""
    values = dict(
        X_WB=RigidTransform([0.0, 0.0, 0.73]),
        X_WHead=RigidTransform([0.0, 0.0, 1.23]),
        X_WHand={"right": RigidTransform([0.27, -0.29, 0.64]), "left": RigidTransform([0.27, 0.29, 0.64])},
        X_WSole={"left": RigidTransform([0.0, 0.095, 0.0]), "right": RigidTransform([0.0, -0.095, 0.0])},
        free_foot=None, support_feet=("left", "right"),
        measured_soles={"left": np.array([0.0, 0.095, 0.0, 0.0]), "right": np.array([0.0, -0.095, 0.0, 0.0])},
        fz={"left": 290.0, "right": 290.0}, zmp=np.array([0.01, 0.0]), capture_step=False,
        max_linear_speed=0.05, zmp_margin=0.01)
    values.update(changes)
    return GovernorInputs(**values)


def command(target: str, angular=(0, 0, 0), linear=(0, 0, 0)) -> np.ndarray:
    twists = np.zeros(36)
    twists[SLICE[target]] = [*angular, *linear]
    return twists


def moved(X: RigidTransform, twist: np.ndarray, dt: float = DT) -> RigidTransform:
    """X after one step of a twist [w; v] in W (rotation about the frame's origin)."""
    w, v = np.asarray(twist[:3]), np.asarray(twist[3:])
    angle = float(np.linalg.norm(w)) * dt
    R = X.rotation()
    if angle > 0:
        R = RotationMatrix(AngleAxis(angle, w / np.linalg.norm(w))) @ R
    return RigidTransform(R, X.translation() + v * dt)


POSE_OF = {"torso": ("X_WB", None), "head": ("X_WHead", None), "right_hand": ("X_WHand", "right"),
           "left_hand": ("X_WHand", "left"), "right_foot": ("X_WSole", "right"), "left_foot": ("X_WSole", "left")}


def drive(g: CommandGovernor, inputs: GovernorInputs, cmd: np.ndarray, target: str, ticks: int, each=None):
    """Applies the governor ``ticks`` times, moving ``target``'s pose in ``inputs`` by the
    governed twist each tick; ``each(out)`` sees every tick's result. Returns the last."""
    attr, key = POSE_OF[target]
    for _ in range(ticks):
        out = g.apply(cmd, inputs, 1.0)
        twist = out.twists[SLICE[target]]
        if key is None:
            setattr(inputs, attr, moved(getattr(inputs, attr), twist))
        else:
            getattr(inputs, attr)[key] = moved(getattr(inputs, attr)[key], twist)
        if each is not None and each(out):
            break
    return out


def test_wall_scale_is_proportional_to_the_distance_left_and_passes_motion_away():
    assert wall_scale(0.0, -1.0, 1.0, 0.5, 0.2) == 1.0
    assert wall_scale(0.9, -1.0, 1.0, 0.5, 0.2) == pytest.approx(0.5)
    assert wall_scale(1.0, -1.0, 1.0, 0.5, 0.2) == 0.0
    assert wall_scale(1.0, -1.0, 1.0, -0.5, 0.2) == 1.0   # away from the wall
    assert wall_scale(1.2, -1.0, 1.0, 0.5, 0.2) == 0.0    # beyond it: never further


def test_a_full_torso_roll_and_pitch_command_stops_inside_its_range_without_a_jerk():
    """The issue's example: lever [-0.9, 0.9, 0] on the torso at 0.2 rad/s for 20 s."""
    g = governor()
    inputs = standing()
    cmd = command("torso", angular=(-0.18, 0.18, 0.0))
    rates = []
    out = drive(g, inputs, cmd, "torso", 4000, each=lambda o: rates.append(o.twists[SLICE["torso"]][:3]))
    roll, pitch, _ = RollPitchYaw(inputs.X_WB.rotation()).vector()
    assert roll >= g.limits.torso_roll[0] - 1e-9 and pitch <= g.limits.torso_pitch[1] + 1e-9
    assert roll < g.limits.torso_roll[0] + 0.005 and pitch > g.limits.torso_pitch[1] - 0.005   # slowed, not refused
    steps = np.abs(np.diff(np.array(rates), axis=0)).max()
    assert steps < 0.18 * DT / g.limits.attitude_band * 1.5   # the speed falls with the distance, tick by tick
    assert any(limit == GovernorLimit.TORSO_ATTITUDE for limit, _, _ in out.limits)


def test_torso_yaw_is_measured_from_the_soles_mean_yaw():
    g = governor()
    yawed = RotationMatrix(RollPitchYaw(0, 0, 0.3))
    inputs = standing(X_WB=RigidTransform(RotationMatrix(RollPitchYaw(0, 0, 0.75)), [0, 0, 0.73]),
                      X_WSole={"left": RigidTransform(yawed, [0, 0.095, 0]),
                               "right": RigidTransform(yawed, [0, -0.095, 0])})
    out = g.apply(command("torso", angular=(0, 0, 0.2)), inputs, 1.0)   # 0.45 rad from the feet: 0.5 wall
    assert out.twists[SLICE["torso"]][2] == pytest.approx(0.2 * 0.5, rel=1e-6)
    out = g.apply(command("torso", angular=(0, 0, -0.2)), inputs, 1.0)  # back toward the feet: passes
    assert out.twists[SLICE["torso"]][2] == pytest.approx(-0.2)


def test_head_attitude_is_bounded_relative_to_the_waist():
    g = governor()
    inputs = standing()
    cmd = command("head", angular=(0.0, 0.2, 0.2))
    drive(g, inputs, cmd, "head", 3000)
    roll, pitch, yaw = RollPitchYaw(inputs.X_WHead.rotation()).vector()
    assert pitch <= g.limits.head_pitch[1] + 1e-9 and yaw <= g.limits.head_yaw[1] + 1e-9
    assert pitch > g.limits.head_pitch[1] - 0.02 or yaw > g.limits.head_yaw[1] - 0.02


def test_a_hand_driven_through_the_torso_stops_at_its_clearance():
    g = governor()
    inputs = standing()
    cmd = command("right_hand", linear=(-0.05, 0.05, 0.0))   # back and across, into the chest
    drive(g, inputs, cmd, "right_hand", 4000)
    p_B = inputs.X_WB.inverse() @ inputs.X_WHand["right"].translation()
    d, _ = box_distance(p_B, BODY_BOX)
    assert d >= g.limits.hand_body_clearance - 1e-6
    assert p_B[1] > -0.17   # it did slide along the wall, across the front of the body


def test_a_hand_cannot_reach_beyond_its_reach():
    g = governor()
    inputs = standing()
    cmd = command("left_hand", linear=(0.05, 0.02, -0.05))
    drive(g, inputs, cmd, "left_hand", 4000)
    p_B = inputs.X_WB.inverse() @ inputs.X_WHand["left"].translation()
    assert np.linalg.norm(p_B - SHOULDERS["left"]) <= g.limits.hand_reach + 1e-5


def single_support(lift=0.03, **changes):
    """LS: the right foot free, ``lift`` m above the ground, the ZMP in the left sole."""
    values = dict(free_foot="right", support_feet=("left",), fz={"left": 580.0, "right": 0.0},
                  zmp=np.array([0.01, 0.105]),
                  X_WSole={"left": RigidTransform([0.0, 0.095, 0.0]), "right": RigidTransform([0.0, -0.095, lift])})
    values.update(changes)
    return standing(**values)


def corner_heights(X_WF: RigidTransform, side="right") -> np.ndarray:
    corners = np.column_stack([sole_corners(side), np.zeros(4)])
    return np.array([(X_WF @ c)[2] for c in corners])


def test_a_free_foot_rotated_toward_the_ground_keeps_every_corner_above_its_clearance():
    """The issue's example: a rotate command (about [-0.1, 0.8, 0.5]) with the sole 3 cm up."""
    g = governor()
    inputs = single_support()
    cmd = command("right_foot", angular=(-0.02, 0.16, 0.1))
    lowest = []
    out = drive(g, inputs, cmd, "right_foot", 2000,
                each=lambda o: lowest.append(corner_heights(inputs.X_WSole["right"]).min()))
    assert min(lowest) >= g.limits.foot_corner_clearance - 2e-4
    assert any(limit == GovernorLimit.FOOT_CORNER_CLEARANCE for limit, _, _ in out.limits)


def test_a_level_free_foot_may_come_down_to_land():
    g = governor()
    inputs = single_support(lift=0.004)
    out = g.apply(command("right_foot", linear=(0, 0, -0.05)), inputs, 1.0)
    assert out.twists[SLICE["right_foot"]][5] == pytest.approx(-0.05)   # the supervisor's landing speed applies later


def test_without_levelling_a_tilted_free_foot_is_not_lowered_below_its_clearance():
    g = governor(landing_level_rate=0.0)
    tilted = RotationMatrix(RollPitchYaw(0.0, 0.2, 0.0))
    inputs = single_support(X_WSole={"left": RigidTransform([0.0, 0.095, 0.0]),
                                     "right": RigidTransform(tilted, [0.0, -0.095, 0.045])})
    drive(g, inputs, command("right_foot", linear=(0, 0, -0.05)), "right_foot", 2000)
    assert corner_heights(inputs.X_WSole["right"]).min() >= g.limits.foot_corner_clearance - 2e-4


def test_the_free_foot_stays_in_its_workspace():
    g = governor()
    inputs = single_support(lift=0.05)
    cmd = command("right_foot", linear=(0.05, -0.05, 0.05))    # forward, outward, up
    drive(g, inputs, cmd, "right_foot", 8000)
    p = inputs.X_WSole["right"].translation() - inputs.X_WSole["left"].translation()
    assert p[0] <= g.limits.foot_x[1] + 1e-6 and -p[1] <= g.limits.foot_y[1] + 1e-6
    assert p[2] <= g.limits.foot_max_height + 1e-6
    assert p[0] > g.limits.foot_x[1] - 0.005   # it got there


def test_a_free_foot_that_meets_the_ground_without_a_down_command_is_held():
    g = governor()
    inputs = single_support(lift=0.02, fz={"left": 480.0, "right": 90.0})
    out = g.apply(command("right_foot", angular=(0.0, 0.1, 0.0), linear=(0.03, 0.0, 0.0)), inputs, 1.0)
    assert not out.twists[SLICE["right_foot"]].any()
    assert out.held_foot == "right"
    assert out.limits[0][0] == GovernorLimit.FOOT_UNEXPECTED_CONTACT
    lifted = g.apply(command("right_foot", linear=(0.03, 0.0, 0.02)), inputs, 1.0)
    assert lifted.twists[SLICE["right_foot"]][5] == pytest.approx(0.02) and lifted.twists[SLICE["right_foot"]][3] == 0
    landing = g.apply(command("right_foot", linear=(0.0, 0.0, -0.02)), inputs, 1.0)   # asked for: a touchdown
    assert landing.held_foot is None


def test_the_upper_body_slows_within_the_fall_time_as_the_zmp_nears_the_edge():
    g = governor()
    inputs = single_support(zmp=np.array([0.13, 0.105]))   # 5 mm from the left sole's front edge
    factor = 1.0
    cmd = command("right_hand", linear=(0.05, 0, 0)) + command("torso", angular=(0, 0.2, 0))
    history = []
    for _ in range(int(0.1 / DT)):
        out = g.apply(cmd, inputs, factor)
        factor = out.balance_factor
        history.append(factor)
    assert history[0] == pytest.approx(1.0 - DT / g.limits.slow_fall_time)   # no jump
    assert factor == 0.0 and not out.twists[SLICE["right_hand"]].any()
    inputs.zmp = np.array([0.01, 0.105])                   # back at the sole's centre
    for _ in range(int(g.limits.slow_rise_time / DT) + 1):
        factor = g.apply(cmd, inputs, factor).balance_factor
    assert factor == 1.0


def test_the_upper_body_is_held_during_a_capture_step():
    g = governor()
    inputs = standing(capture_step=True)
    factor = 1.0
    for _ in range(int(g.limits.slow_fall_time / DT) + 1):
        out = g.apply(command("torso", angular=(0.1, 0, 0)), inputs, factor)
        factor = out.balance_factor
    assert factor == 0.0 and not out.twists.any()


def test_disabled_passes_everything():
    g = governor(enabled=False)
    cmd = command("torso", angular=(0.2, 0.2, 0.2))
    inputs = standing(X_WB=RigidTransform(RotationMatrix(RollPitchYaw(0.5, 0.5, 0)), [0, 0, 0.73]))
    assert np.array_equal(g.apply(cmd, inputs, 1.0).twists, cmd)


@pytest.mark.parametrize("field, value, words", [
    ("torso_roll", [0.1, -0.1], "lower < upper"),
    ("torso_pitch", [-0.1, 0.6], "30 deg"),
    ("head_roll", [0.1, 0.2], "contain 0"),
    ("attitude_band", 0.0, "positive"),
    ("foot_corner_clearance", -0.01, "non-negative"),
    ("foot_level_tilt", 0.5, "below foot_tilt"),
    ("contact_force", math.nan, "positive"),
])
def test_a_bad_limit_names_its_field(field, value, words):
    with pytest.raises(ValueError, match=rf"governor\.{field}:.*{words}"):
        GovernorLimits(**{field: value}).validate()


def test_a_down_command_levels_a_tilted_free_sole_and_then_lets_it_land():
    g = governor()
    tilted = RotationMatrix(RollPitchYaw(0.1, 0.25, 0.0))
    inputs = single_support(X_WSole={"left": RigidTransform([0.0, 0.095, 0.0]),
                                     "right": RigidTransform(tilted, [0.0, -0.095, 0.05])})
    cmd = command("right_foot", angular=(0.0, 0.1, 0.0), linear=(0, 0, -0.02))   # still rotating it down
    drive(g, inputs, cmd, "right_foot", 1600,   # no ground here: until a corner reaches it
          each=lambda o: corner_heights(inputs.X_WSole["right"]).min() <= 0.0)
    roll, pitch, _ = RollPitchYaw(inputs.X_WSole["right"].rotation()).vector()
    assert max(abs(roll), abs(pitch)) < g.limits.foot_level_tilt
    assert corner_heights(inputs.X_WSole["right"]).max() < 0.003, "it reached the ground level, flat"


def test_the_support_polygon_depth_matches_the_hull_of_the_soles():
    from systems.supervision.command_governor import depth_inside, support_polygon
    from systems.zmp import convex_hull, distance_inside_polygon, sole_polygon_in_world
    inputs = standing(measured_soles={"left": np.array([0.05, 0.1, 0.0, 0.3]),
                                      "right": np.array([-0.02, -0.12, 0.0, -0.2])})
    corners = {s: sole_corners(s) for s in ("left", "right")}
    hull = convex_hull(np.vstack([sole_polygon_in_world(s, inputs.measured_soles[s][:2], inputs.measured_soles[s][3])
                                  for s in ("left", "right")]))
    for p in ([0.0, 0.0], [0.2, 0.1], [0.05, 0.3], [-0.2, -0.05]):
        assert depth_inside(p, support_polygon(inputs, corners)) == pytest.approx(distance_inside_polygon(np.array(p), hull))
