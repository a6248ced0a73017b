"""ZMP and support-polygon math (plain numpy).

Wrenches are 6-vectors in Drake's order [torque; force], world axes. A sole's polygon is
its robot description's (``robot``, default the project's model).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from models.robot_description import HUMANOID, RobotDescription


def shift_wrench(wrench_about_A: np.ndarray, p_WA: np.ndarray, p_WB: np.ndarray) -> np.ndarray:
    """The same wrench about point B: tau_B = tau_A + (p_WA - p_WB) x f."""
    return np.array(shift_wrench_floats([float(v) for v in wrench_about_A], [float(v) for v in p_WA],
                                        [float(v) for v in p_WB]))


def shift_wrench_floats(wrench_about_A, p_WA, p_WB) -> tuple:
    """:func:`shift_wrench` on plain floats in and out (6-tuple): np.cross / np.r_ on
    3-vectors cost ~10 us each, and this runs per contact point and tick."""
    tx, ty, tz, fx, fy, fz = wrench_about_A
    dx, dy, dz = p_WA[0] - p_WB[0], p_WA[1] - p_WB[1], p_WA[2] - p_WB[2]
    return (tx + dy * fz - dz * fy, ty + dz * fx - dx * fz, tz + dx * fy - dy * fx, fx, fy, fz)


def zmp_from_wrenches(wrenches, points, *, z_ground: float = 0.0, min_normal_force: float = 1.0):
    """ZMP (2, m, W) on the plane z = z_ground of wrenches ``wrenches[i]`` about ``points[i]``.

    The ZMP is the point of that plane about which the total ground-reaction
    moment has no horizontal component: p_x = -tau_y / f_z, p_y = tau_x / f_z
    (moments about the plane's origin). Returns (zmp, f_z total); the ZMP is
    NaN when f_z is below ``min_normal_force`` (N), i.e. nothing stands on the ground.
    """
    O = np.array([0.0, 0.0, z_ground])
    total = np.zeros(6)
    for w, p in zip(wrenches, points):
        total += shift_wrench(np.asarray(w, float), np.asarray(p, float), O)
    fz = total[5]
    if fz < min_normal_force:
        return np.full(2, np.nan), fz
    return np.array([-total[1] / fz, total[0] / fz]), fz


def sole_polygon_in_world(side: str, p_WS: np.ndarray, yaw: float, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """Corners (4x2, m, W) of ``robot``'s ``side`` sole polygon for a sole at ``p_WS`` with ``yaw`` (rad)."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    return robot.sole_corners(side) @ R.T + np.asarray(p_WS)[:2]


def sole_polygon(side: str, p_WS: np.ndarray, R_WS: np.ndarray, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """Corners (4x2, m, W) of ``robot``'s ``side`` sole polygon for a sole at ``p_WS`` with
    orientation ``R_WS`` (its 2x2 top-left block: the sole's plan-view rotation)."""
    return np.asarray(p_WS[:2]) + sole_corners_local(side, robot) @ np.asarray(R_WS)[:2, :2].T


def sole_centre(side: str, p_WS: np.ndarray, R_WS: np.ndarray, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """Centre (2, m, W) of ``robot``'s ``side`` sole polygon for a sole at ``p_WS`` with orientation ``R_WS``."""
    return np.asarray(p_WS[:2]) + np.asarray(R_WS)[:2, :2] @ sole_centre_local(side, robot)


@functools.lru_cache(maxsize=16)
def sole_corners_local(side: str, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """``robot.sole_corners(side)`` (4x2, m, sole frame), read-only: built once, not per tick."""
    return _read_only(robot.sole_corners(side))


@functools.lru_cache(maxsize=16)
def sole_corner_points(side: str, robot: RobotDescription = HUMANOID) -> tuple:
    """:func:`sole_corners_local` as ``((x, y), ...)`` floats (m, sole frame,
    counter-clockwise), for the plain-float per-tick paths."""
    return tuple(map(tuple, sole_corners_local(side, robot).tolist()))


@functools.lru_cache(maxsize=16)
def sole_centre_local(side: str, robot: RobotDescription = HUMANOID) -> np.ndarray:
    """``robot.sole_center(side)`` (2, m, sole frame), read-only: built once, not per tick."""
    return _read_only(robot.sole_center(side))


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)  # shared by every caller
    return a


def distance_inside_polygon(p: np.ndarray, corners: np.ndarray) -> float:
    """Signed distance (m) from ``p`` to the edges of a convex counter-clockwise polygon:
    positive inside, negative outside (the smallest edge distance)."""
    return nearest_edge(p, corners)[2]


def nearest_edge(p: np.ndarray, corners: np.ndarray) -> tuple:
    """(a corner of, inward unit normal of, signed distance to) the edge of a convex
    counter-clockwise polygon whose line is nearest inside ``p``: the edge that sets
    :func:`distance_inside_polygon`."""
    corners = np.asarray(corners, float)
    best = (None, None, np.inf)
    p = np.asarray(p)
    for a, normal_in in _polygon_edges(corners.tobytes(), len(corners)):
        d = float(normal_in @ (p - a))
        if d < best[2]:
            best = (a, normal_in, d)
    return best


@functools.lru_cache(maxsize=256)
def _polygon_edges(corners: bytes, n: int) -> tuple:
    """((corner, inward unit normal), ...) of each edge of the polygon whose ``n`` corners
    (float64, row-major) are ``corners``: cached, since the support polygon stands still
    for many ticks while its normals cost most of :func:`nearest_edge`."""
    points = np.frombuffer(corners).reshape(n, 2)  # read-only: shared by every caller
    edges = []
    for i in range(n):
        a = points[i]
        edge = points[(i + 1) % n] - a
        length = math.sqrt(edge.dot(edge))  # np.linalg.norm's own formula
        edges.append((a, _read_only(np.array([-edge[1] / length, edge[0] / length]))))
    return tuple(edges)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of 2-D points (N x 2, m)."""
    return np.array(hull_of_points(map(tuple, np.asarray(points, float).tolist())))


def hull_of_points(points) -> list:
    """Counter-clockwise convex hull (Andrew's monotone chain) of 2-D points given as
    ``(x, y)`` floats, as a list of them: plain floats, for the per-tick paths."""
    pts = sorted(points)
    if len(pts) <= 2:
        return pts

    def half(sequence):
        chain = []
        for p in sequence:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0.0:
                chain.pop()
            chain.append(p)
        return chain[:-1]

    return half(pts) + half(reversed(pts))


def _cross(o, a, b) -> float:
    """z of (a - o) x (b - o) for 2-D points: > 0 when o, a, b turn counter-clockwise."""
    (ox, oy), (ax, ay), (bx, by) = o, a, b
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


def depth_inside(p, corners: list) -> float:
    """Signed distance (m) of the point ``p`` inside a convex counter-clockwise polygon
    given as ``(x, y)`` floats (negative outside): the smallest distance to an edge's
    line (:func:`distance_inside_polygon` on plain floats)."""
    px, py = float(p[0]), float(p[1])
    depth = math.inf
    for (ax, ay), (bx, by) in zip(corners, [*corners[1:], *corners[:1]]):
        ex, ey = bx - ax, by - ay
        depth = min(depth, (ex * (py - ay) - ey * (px - ax)) / math.hypot(ex, ey))
    return depth


def distance_to_edge_along(p: np.ndarray, direction: np.ndarray, corners: np.ndarray) -> float:
    """Distance (m) from ``p``, inside a convex counter-clockwise polygon, to the polygon's
    boundary along ``direction`` (a 2-vector, normalized here): where that ray leaves it.
    ValueError if ``p`` is outside the polygon."""
    p = np.asarray(p, float)
    u = np.asarray(direction, float)
    u = u / np.linalg.norm(u)
    exit_distance = np.inf
    n = len(corners)
    for i in range(n):
        a, b = corners[i], corners[(i + 1) % n]
        edge = b - a
        normal_out = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)
        gap = float(normal_out @ (a - p))      # >= 0: p is on the inner side of this edge
        if gap < -1e-12:
            raise ValueError(f"point {p.tolist()} is outside the polygon")
        rate = float(normal_out @ u)
        if rate > 1e-12:
            exit_distance = min(exit_distance, gap / rate)
    return float(exit_distance)
