"""BalanceOverlay: the balance quantities drawn in Meshcat, for the live operator."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from models.robot_description import HUMANOID, RobotDescription
from systems.stepping.capture_step import capture_point
from systems.sole_poses import SolePoses
from systems.zmp import convex_hull, distance_inside_polygon, sole_polygon_in_world

SIDES = ("left", "right")
#: Height (m) above the lower sole of the plane the ground marks are drawn on: the top of
#: the feet (``models/make_humanoid.py`` makes them 8 cm tall) plus 2 mm, so that the
#: feet do not hide the ZMP and the polygon. The marks' x, y are exact.
MARK_HEIGHT = 0.082
ZMP_RGBA = Rgba(0.9, 0.1, 0.1, 1.0)
COM_RGBA = Rgba(0.1, 0.6, 0.1, 1.0)
R_REF_RGBA = Rgba(0.1, 0.3, 0.9, 0.9)
CAPTURE_POINT_RGBA = Rgba(0.8, 0.1, 0.8, 0.9)
POLYGON_OK_RGBA = Rgba(0.2, 0.8, 0.2, 0.45)
POLYGON_EDGE_RGBA = Rgba(1.0, 0.55, 0.0, 0.6)


@dataclass
class OverlayGeometry:
    """What the overlay draws, in W (m)."""
    zmp: np.ndarray | None         # (3) on the ground, None when no foot is loaded
    com_ground: np.ndarray         # (3) the CoM's ground projection
    com: np.ndarray                # (3)
    r_ref_ground: np.ndarray       # (3) the supervisor's CoM reference, on the ground
    capture_point: np.ndarray      # (3) the CoM's capture point (linear inverted pendulum), on the ground
    polygon: np.ndarray            # (N+1, 3) the support polygon, closed (first vertex repeated)
    zmp_margin: float              # m, the ZMP's distance inside the polygon (-inf without a ZMP)


def overlay_geometry(zmp, com, r_ref, sole_poses, support_feet, com_velocity=(0.0, 0.0, 0.0),
                     robot: RobotDescription = HUMANOID) -> OverlayGeometry:
    """The marks for one instant.

    ``zmp`` (2, NaN when unloaded), ``com`` (3), ``r_ref`` (3), ``com_velocity`` (3, m/s),
    ``sole_poses`` (8:
    [x, y, z, yaw] of the left, then the right sole), ``support_feet`` (2: left,
    right, 1.0 = support). The support polygon is the hull of the support soles
    (``robot``'s sole polygons; both soles when neither is a support).
    """
    poses = SolePoses.from_vector(np.asarray(sole_poses, float))
    ground = float(min(poses.heights())) + MARK_HEIGHT
    sides = [side for i, side in enumerate(SIDES) if support_feet[i] > 0.5] or list(SIDES)
    corners = [sole_polygon_in_world(side, poses.position(side), poses.yaw(side), robot) for side in sides]
    hull = convex_hull(np.vstack(corners))
    polygon = np.c_[np.vstack([hull, hull[:1]]), np.full(len(hull) + 1, ground)]
    zmp = np.asarray(zmp, float)
    has_zmp = bool(np.all(np.isfinite(zmp)))
    com = np.asarray(com, float)
    xi, _ = capture_point(com, com_velocity, z_ground=ground - MARK_HEIGHT)
    return OverlayGeometry(
        zmp=np.r_[zmp, ground] if has_zmp else None,
        com_ground=np.r_[com[:2], ground], com=com.copy(),
        r_ref_ground=np.r_[np.asarray(r_ref, float)[:2], ground],
        capture_point=np.r_[xi, ground],
        polygon=polygon,
        zmp_margin=distance_inside_polygon(zmp, hull) if has_zmp else -np.inf)


class BalanceOverlay(LeafSystem):
    """Draws, under ``prefix`` in ``meshcat``, every ``publish_period`` s: the measured
    ZMP (red ball), the CoM (green ball, with a line down to its ground projection), the
    supervisor's CoM reference r_ref (blue ball), the CoM's capture point xi = c + v /
    omega (magenta ball: when it leaves the polygon by ``stabilizer.step.trigger``, or
    comes within ``stabilizer.step.early_margin`` of an edge a step can reach beyond, the
    stabilizer steps) and the support polygon (the hull of the
    support soles, filled: green while the ZMP is more than ``edge_margin`` m inside
    it, orange otherwise). The ground marks lie on a plane ``MARK_HEIGHT`` above the
    lower sole, just above the feet. The ZMP is hidden while no foot is loaded. The sole
    polygons are ``robot``'s (a robot description, default the project's model).

    Input ports:
      - ``zmp`` (2, m), ``com`` (3, m), ``r_ref`` (3, m), ``com_velocity`` (3, m/s): W.
      - ``sole_poses`` (8): [x, y, z (m), yaw (rad)] of the left, then the right sole.
      - ``support_feet`` (2): [left, right], 1.0 = support.

    A publish event only: it has no state and computes nothing the controllers use.
    """

    def __init__(self, meshcat: Meshcat, *, publish_period: float = 1.0 / 30.0,
                 prefix: str = "/balance", edge_margin: float = 0.01, ball_radius: float = 0.012,
                 robot: RobotDescription = HUMANOID):
        super().__init__()
        self._robot = robot
        if not publish_period > 0:
            raise ValueError(f"publish_period: {publish_period!r} is not allowed; must be > 0 s")
        self._meshcat = meshcat
        self._prefix = prefix.rstrip("/")
        self._edge_margin = float(edge_margin)
        self._zmp_port = self.DeclareVectorInputPort("zmp", 2)
        self._com_port = self.DeclareVectorInputPort("com", 3)
        self._r_ref_port = self.DeclareVectorInputPort("r_ref", 3)
        self._com_velocity_port = self.DeclareVectorInputPort("com_velocity", 3)
        self._sole_poses_port = self.DeclareVectorInputPort("sole_poses", SolePoses.SIZE)
        self._support_feet_port = self.DeclareVectorInputPort("support_feet", 2)
        self.DeclarePeriodicPublishEvent(period_sec=publish_period, offset_sec=0.0, publish=self._draw)
        self.DeclareForcedPublishEvent(self._draw)
        for name, rgba in (("zmp", ZMP_RGBA), ("com", COM_RGBA), ("r_ref", R_REF_RGBA),
                           ("capture_point", CAPTURE_POINT_RGBA)):
            meshcat.SetObject(self.path(name), Sphere(ball_radius), rgba)
        self._last_polygon = None

    def path(self, name: str) -> str:
        """The Meshcat path of a mark: ``zmp``, ``com``, ``com_line``, ``r_ref``,
        ``capture_point``, ``support_polygon``."""
        return f"{self._prefix}/{name}"

    def get_zmp_input_port(self):
        return self._zmp_port

    def get_com_input_port(self):
        return self._com_port

    def get_r_ref_input_port(self):
        return self._r_ref_port

    def get_com_velocity_input_port(self):
        return self._com_velocity_port

    def get_sole_poses_input_port(self):
        return self._sole_poses_port

    def get_support_feet_input_port(self):
        return self._support_feet_port

    def _draw(self, context) -> None:
        g = overlay_geometry(self._zmp_port.Eval(context), self._com_port.Eval(context),
                             self._r_ref_port.Eval(context), self._sole_poses_port.Eval(context),
                             self._support_feet_port.Eval(context), self._com_velocity_port.Eval(context),
                             self._robot)
        mc = self._meshcat
        mc.SetProperty(self.path("zmp"), "visible", g.zmp is not None)
        if g.zmp is not None:
            mc.SetTransform(self.path("zmp"), RigidTransform(g.zmp))
        mc.SetTransform(self.path("com"), RigidTransform(g.com))
        mc.SetTransform(self.path("r_ref"), RigidTransform(g.r_ref_ground))
        mc.SetTransform(self.path("capture_point"), RigidTransform(g.capture_point))
        mc.SetLine(self.path("com_line"), np.c_[g.com, g.com_ground], 2.0, COM_RGBA)
        ok = g.zmp_margin > self._edge_margin
        key = (np.round(g.polygon, 3).tobytes(), ok)
        if key != self._last_polygon:   # the support polygon changes only when a foot moves
            vertices = g.polygon[:-1]
            fan = np.array([[0, i, i + 1] for i in range(1, len(vertices) - 1)], dtype=np.int32)
            mc.SetTriangleMesh(self.path("support_polygon"), vertices.T.copy(order="F"),
                               fan.T.copy(order="F"), POLYGON_OK_RGBA if ok else POLYGON_EDGE_RGBA)
            self._last_polygon = key
