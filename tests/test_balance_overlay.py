"""BalanceOverlay: the marks' geometry, what the system sends to Meshcat, and its place in the diagram."""
import numpy as np
import pytest

from systems.balance_overlay import (MARK_HEIGHT, POLYGON_EDGE_RGBA, POLYGON_OK_RGBA, BalanceOverlay,
                                     overlay_geometry)

SOLES = np.array([0.0, 0.095, 0.0, 0.0, 0.0, -0.095, 0.0, 0.0])   # left, right [x, y, z, yaw]
COM = np.array([0.0125, 0.0, 0.76])
R_REF = np.array([0.0125, 0.02, 0.76])
COM_VELOCITY = np.array([0.3, 0.0, 0.0])
OMEGA = np.sqrt(9.81 / COM[2])


def test_double_support_polygon_is_the_hull_of_both_soles():
    g = overlay_geometry([0.0125, 0.0], COM, R_REF, SOLES, [1.0, 1.0])
    np.testing.assert_allclose(g.capture_point, [0.0125, 0.0, MARK_HEIGHT])   # at rest: below the CoM
    xy = g.polygon[:-1, :2]
    assert len(xy) == 4                                         # the two soles' outer corners
    assert xy[:, 0].min() == pytest.approx(-0.11) and xy[:, 0].max() == pytest.approx(0.135)
    assert xy[:, 1].min() == pytest.approx(-0.155) and xy[:, 1].max() == pytest.approx(0.155)
    np.testing.assert_allclose(g.polygon[0], g.polygon[-1])    # closed
    np.testing.assert_allclose(g.polygon[:, 2], MARK_HEIGHT)
    np.testing.assert_allclose(g.zmp, [0.0125, 0.0, MARK_HEIGHT])
    np.testing.assert_allclose(g.com_ground, [0.0125, 0.0, MARK_HEIGHT])
    np.testing.assert_allclose(g.r_ref_ground, [0.0125, 0.02, MARK_HEIGHT])
    assert g.zmp_margin == pytest.approx(0.11 + 0.0125)        # nearest edge: the heel


def test_single_support_polygon_is_the_support_sole_and_no_zmp_when_unloaded():
    g = overlay_geometry([0.0125, 0.15], COM, R_REF, SOLES, [1.0, 0.0])
    xy = g.polygon[:-1, :2]
    assert xy[:, 1].min() == pytest.approx(0.015) and xy[:, 1].max() == pytest.approx(0.155)
    assert g.zmp_margin == pytest.approx(0.005)                # 5 mm inside the outer edge
    g = overlay_geometry([np.nan, np.nan], COM, R_REF, SOLES, [1.0, 0.0])
    assert g.zmp is None and g.zmp_margin == -np.inf


class RecordingMeshcat:
    """Takes the Meshcat calls the overlay makes and keeps the last one per path."""

    def __init__(self):
        self.objects, self.transforms, self.properties, self.lines = {}, {}, {}, {}
        self.line_calls = 0
        self.meshes, self.mesh_calls = {}, 0

    def SetObject(self, path, shape, rgba):
        self.objects[path] = (shape, rgba)

    def SetTransform(self, path, X):
        self.transforms[path] = X.translation().copy()

    def SetProperty(self, path, prop, value):
        self.properties[(path, prop)] = value

    def SetLine(self, path, vertices, line_width, rgba):
        self.lines[path] = (np.array(vertices), rgba)
        self.line_calls += 1

    def SetTriangleMesh(self, path, vertices, faces, rgba):
        self.meshes[path] = (np.array(vertices), np.array(faces), rgba)
        self.mesh_calls += 1


@pytest.fixture
def drawn():
    meshcat = RecordingMeshcat()
    overlay = BalanceOverlay(meshcat, edge_margin=0.01)
    context = overlay.CreateDefaultContext()
    overlay.get_com_input_port().FixValue(context, COM)
    overlay.get_com_velocity_input_port().FixValue(context, COM_VELOCITY)
    overlay.get_r_ref_input_port().FixValue(context, R_REF)
    overlay.get_sole_poses_input_port().FixValue(context, SOLES)
    overlay.get_support_feet_input_port().FixValue(context, [1.0, 0.0])
    return meshcat, overlay, context


def test_publish_places_the_marks(drawn):
    meshcat, overlay, context = drawn
    assert set(meshcat.objects) == {overlay.path(n) for n in ("zmp", "com", "r_ref", "capture_point")}
    overlay.get_zmp_input_port().FixValue(context, [0.0125, 0.085])      # the left sole's centre
    overlay.ForcedPublish(context)
    np.testing.assert_allclose(meshcat.transforms[overlay.path("zmp")], [0.0125, 0.085, MARK_HEIGHT])
    np.testing.assert_allclose(meshcat.transforms[overlay.path("com")], COM)
    np.testing.assert_allclose(meshcat.transforms[overlay.path("r_ref")], [0.0125, 0.02, MARK_HEIGHT])
    # the capture point, c + v / omega on the ground plane: 0.3 m/s forward puts it 8.5 cm ahead
    np.testing.assert_allclose(meshcat.transforms[overlay.path("capture_point")],
                               [0.0125 + 0.3 / OMEGA, 0.0, MARK_HEIGHT])
    assert meshcat.properties[(overlay.path("zmp"), "visible")] is True
    vertices, faces, rgba = meshcat.meshes[overlay.path("support_polygon")]
    assert vertices.shape == (3, 4) and rgba == POLYGON_OK_RGBA    # the left sole, filled
    assert faces.shape == (3, 2) and faces.min() == 0 and faces.max() == 3
    line, _ = meshcat.lines[overlay.path("com_line")]
    np.testing.assert_allclose(line.T, [COM, [COM[0], COM[1], MARK_HEIGHT]])


def test_polygon_turns_orange_at_the_edge_and_is_resent_only_on_change(drawn):
    meshcat, overlay, context = drawn
    overlay.get_zmp_input_port().FixValue(context, [0.0125, 0.085])
    overlay.ForcedPublish(context)
    calls = meshcat.mesh_calls
    overlay.ForcedPublish(context)
    assert meshcat.mesh_calls == calls                     # the same polygon is not resent
    overlay.get_zmp_input_port().FixValue(context, [0.13, 0.085])         # 5 mm from the toe
    overlay.ForcedPublish(context)
    assert meshcat.meshes[overlay.path("support_polygon")][2] == POLYGON_EDGE_RGBA
    assert meshcat.mesh_calls == calls + 1
    overlay.get_zmp_input_port().FixValue(context, [np.nan, np.nan])
    overlay.ForcedPublish(context)
    assert meshcat.properties[(overlay.path("zmp"), "visible")] is False


def test_rejects_a_non_positive_period():
    with pytest.raises(ValueError, match="publish_period"):
        BalanceOverlay(RecordingMeshcat(), publish_period=0.0)


def test_the_diagram_draws_it_in_meshcat():
    from conftest import make_local_meshcat
    from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
    from diagrams.scenario import load_scenario
    meshcat = make_local_meshcat()
    scenario = load_scenario("standing")
    scenario.duration = 0.1
    station = MakeHumanoidDiagram(scenario, meshcat=meshcat)
    overlay = station.systems["balance_overlay"]
    result = simulate(station)
    assert not result.fell
    for name in ("zmp", "com", "com_line", "r_ref", "capture_point", "support_polygon"):
        assert meshcat.HasPath(overlay.path(name)), name
    assert "balance_overlay" not in {s.get_name() for s in MakeHumanoidDiagram(scenario).diagram.GetSystems()}
