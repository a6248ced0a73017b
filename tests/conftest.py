import collections
import os

import pytest

os.environ.setdefault("DRAKE_ALLOW_NETWORK", "none")
os.environ.setdefault("MPLBACKEND", "Agg")


def make_local_meshcat():
    """A Meshcat server on localhost for tests.

    The suite runs with DRAKE_ALLOW_NETWORK=none, which also disables Meshcat;
    Meshcat only listens on localhost, so its construction alone is allowed here
    (``DRAKE_ALLOW_NETWORK=meshcat`` for that call: still no package downloads).
    """
    from pydrake.geometry import Meshcat, MeshcatParams

    saved = os.environ.get("DRAKE_ALLOW_NETWORK")
    os.environ["DRAKE_ALLOW_NETWORK"] = "meshcat"
    try:
        return Meshcat(MeshcatParams(host="localhost"))
    finally:
        if saved is None:
            del os.environ["DRAKE_ALLOW_NETWORK"]
        else:
            os.environ["DRAKE_ALLOW_NETWORK"] = saved


@pytest.fixture(scope="session")
def plant():
    """The humanoid's reference plant (continuous, finalized), shared by the unit tests."""
    from systems.humanoid_model import make_reference_plant

    return make_reference_plant()


@pytest.fixture(scope="session")
def q0(plant):
    """The standing scenario's configuration (a module may define its own ``q0``)."""
    from stabilizer_inputs import standing_q0

    return standing_q0(plant)


@pytest.fixture(scope="session")
def reference(plant, q0):
    """Sole poses and centres, the waist pose, the weight and the CoM of the standing ``q0``."""
    from stabilizer_inputs import standing_reference

    return standing_reference(plant, q0)


def pytest_collection_modifyitems(session, config, items):
    """Modules with the most closed-loop (``slow``) tests first, each module's tests in
    their order: pytest-xdist hands whole modules to its workers in this order
    (``--dist loadscope``), and a long module collected last would run alone at the end."""
    slow = collections.Counter(item.module.__name__ for item in items if item.get_closest_marker("slow"))
    items.sort(key=lambda item: -slow[item.module.__name__])
