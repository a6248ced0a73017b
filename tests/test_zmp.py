import numpy as np
import pytest

from systems.zmp import (convex_hull, distance_inside_polygon, distance_to_edge_along, nearest_edge, shift_wrench,
                         zmp_from_wrenches)


def test_single_foot_pure_force_gives_zmp_at_sole_origin():
    zmp, fz = zmp_from_wrenches([np.r_[0, 0, 0, 0, 0, 500.0]], [np.array([0.1, 0.2, 0.0])])
    np.testing.assert_allclose(zmp, [0.1, 0.2])
    assert fz == 500.0


def test_torque_shifts_zmp():
    # 10 N m about -y under 500 N puts the ZMP 2 cm forward (p_x = -tau_y / f_z)
    zmp, _ = zmp_from_wrenches([np.r_[0, -10.0, 0, 0, 0, 500.0]], [np.zeros(3)])
    np.testing.assert_allclose(zmp, [0.02, 0.0])
    zmp, _ = zmp_from_wrenches([np.r_[5.0, 0, 0, 0, 0, 500.0]], [np.zeros(3)])
    np.testing.assert_allclose(zmp, [0.0, 0.01])


def test_two_feet_weighted_by_normal_force():
    w = [np.r_[0, 0, 0, 0, 0, 300.0], np.r_[0, 0, 0, 0, 0, 100.0]]
    zmp, fz = zmp_from_wrenches(w, [np.array([0, 0.1, 0]), np.array([0.2, -0.1, 0])])
    np.testing.assert_allclose(zmp, [0.05, 0.05])
    assert fz == 400.0


def test_point_forces_equal_their_centre_of_pressure():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.1, 0.1, (6, 3))
    pts[:, 2] = 0
    f = np.c_[rng.uniform(-20, 20, (6, 2)), rng.uniform(10, 100, 6)]
    wrench = sum(np.r_[np.cross(p, fi), fi] for p, fi in zip(pts, f))
    zmp, _ = zmp_from_wrenches([wrench], [np.zeros(3)])
    np.testing.assert_allclose(zmp, (pts[:, :2] * f[:, 2:]).sum(0) / f[:, 2].sum(), atol=1e-12)


def test_shift_wrench_moment_transport():
    w = np.r_[1.0, 2.0, 3.0, 10.0, 0.0, 50.0]
    shifted = shift_wrench(w, np.array([0.1, 0, 0]), np.zeros(3))
    np.testing.assert_allclose(shifted[:3], [1.0, 2.0 - 0.1 * 50.0, 3.0])


def test_unloaded_has_no_zmp():
    zmp, fz = zmp_from_wrenches([np.zeros(6)], [np.zeros(3)])
    assert np.all(np.isnan(zmp)) and fz == 0


def test_polygon_distance_and_hull():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    assert distance_inside_polygon(np.array([0.5, 0.5]), square) == pytest.approx(0.5)
    assert distance_inside_polygon(np.array([1.2, 0.5]), square) == pytest.approx(-0.2)
    hull = convex_hull(np.r_[square, [[0.5, 0.5]]])
    assert len(hull) == 4


def test_distance_to_edge_along_a_ray():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    p = np.array([0.5, 0.25])
    assert distance_to_edge_along(p, [1.0, 0.0], square) == pytest.approx(1.5)
    assert distance_to_edge_along(p, [0.0, 3.0], square) == pytest.approx(0.75)   # not normalized
    assert distance_to_edge_along(p, [-1.0, 0.0], square) == pytest.approx(0.5)
    # Diagonal: leaves through the top edge (y = 1) after 0.75 * sqrt(2).
    assert distance_to_edge_along(p, [1.0, 1.0], square) == pytest.approx(0.75 * np.sqrt(2))
    assert distance_to_edge_along([2.0, 0.5], [1.0, 0.0], square) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="outside"):
        distance_to_edge_along([3.0, 0.5], [1.0, 0.0], square)


def test_sole_polygon_and_centre_from_a_rotation():
    from systems.humanoid_model import sole_center
    from systems.zmp import sole_centre, sole_polygon, sole_polygon_in_world
    yaw = 0.3
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    p = np.array([0.2, -0.1, 0.0])
    for side in ("left", "right"):
        np.testing.assert_allclose(sole_polygon(side, p, R), sole_polygon_in_world(side, p, yaw), atol=1e-12)
        np.testing.assert_allclose(sole_centre(side, p, R), sole_polygon(side, p, R).mean(axis=0), atol=1e-12)
        np.testing.assert_allclose(sole_centre(side, p, np.eye(3)), p[:2] + sole_center(side))


def test_nearest_edge_is_the_edge_that_sets_the_distance():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])   # counter-clockwise
    a, normal_in, d = nearest_edge(np.array([0.9, 0.5]), square)         # inside, near x = 1
    np.testing.assert_allclose(a, [1.0, 0.0])
    np.testing.assert_allclose(normal_in, [-1.0, 0.0])
    assert d == pytest.approx(0.1) == distance_inside_polygon(np.array([0.9, 0.5]), square)
    a, normal_in, d = nearest_edge(np.array([0.5, -0.2]), square)        # outside, below y = 0
    np.testing.assert_allclose(normal_in, [0.0, 1.0])
    assert d == pytest.approx(-0.2)
