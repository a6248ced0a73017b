"""The notebooks run top to bottom (kernel ``python3``) and print the paper's criteria.

Logs are made here through the library, in a tmp dir that is also the notebooks'
working dir. Experiment 2 is 32 simulated seconds: it runs in full only if the
measured speed of Experiment 1 says it takes under 20 s of wall time; otherwise the
notebook gets a synthetic log (``test_plotting.synthetic_log``) saved with save_log.
"""
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

from diagrams.humanoid_diagram import MakeHumanoidDiagram, save_log, simulate  # noqa: E402
from diagrams.scenario import load_scenario  # noqa: E402

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
EXP2_MAX_WALL = 20.0


def run_scenario(name: str, path: Path, duration: float | None = None) -> float:
    """Simulates a shipped scenario, saves its log to ``path``; returns the wall time."""
    scenario = load_scenario(name)
    start = time.perf_counter()
    result = simulate(MakeHumanoidDiagram(scenario), duration=duration)
    save_log(result.log, str(path))
    return time.perf_counter() - start


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    wall1 = run_scenario("experiment1", d / "e1.npz")
    exp1_duration = load_scenario("experiment1").duration
    exp2_duration = load_scenario("experiment2").duration
    if wall1 * exp2_duration / exp1_duration < EXP2_MAX_WALL:
        run_scenario("experiment2", d / "e2.npz")
    else:
        from test_plotting import synthetic_log
        save_log(synthetic_log(), str(d / "e2.npz"))
    return d


def execute(name: str, workdir: Path, monkeypatch, log_path: Path | None = None, **env):
    """Executes notebooks/<name>.ipynb with ``workdir`` as its working dir; returns all
    stream output text."""
    if log_path is None:
        monkeypatch.delenv("FOOT_TELEOP_LOG", raising=False)
    else:
        monkeypatch.setenv("FOOT_TELEOP_LOG", str(log_path))
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    monkeypatch.delenv("MPLBACKEND", raising=False)   # the kernel's own (inline) backend
    nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=300,
                                     resources={"metadata": {"path": str(workdir)}})
    client.execute()   # raises CellExecutionError on any cell error
    text = []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            assert out.output_type != "error", out
            if out.output_type == "stream" and out.name == "stdout":
                text.append(out.text)
    images = sum("image/png" in out.get("data", {}) for cell in nb.cells
                 for out in cell.get("outputs", []))
    assert images >= 2, "the figures were not displayed"
    return "".join(text)


@pytest.mark.parametrize("name", ["experiment1", "experiment2", "push_recovery"])
def test_notebook_is_committed_without_outputs(name):
    nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


@pytest.mark.slow
def test_experiment1_notebook(logs, tmp_path, monkeypatch):
    out = execute("experiment1", tmp_path, monkeypatch, logs / "e1.npz")
    assert f"loaded {logs / 'e1.npz'}" in out
    for needle in ("foot motion starts at t =", "foot x travel:", "max ZMP deviation:",
                   "within the ±15 mm band:"):
        assert needle in out, out


@pytest.mark.slow
def test_experiment2_notebook(logs, tmp_path, monkeypatch):
    out = execute("experiment2", tmp_path, monkeypatch, logs / "e2.npz")
    assert f"loaded {logs / 'e2.npz'}" in out
    assert "LBS->LS at t =" in out or "LBS->LS: not in this log" in out, out
    for needle in ("max right-foot lift:", "ZMP inside the left sole's polygon after LBS->LS:",
                   "support state changes:"):
        assert needle in out, out


@pytest.mark.slow
def test_notebook_simulates_when_the_log_is_missing(tmp_path, monkeypatch):
    """No FOOT_TELEOP_LOG, no log in the working dir: the notebook runs the scenario
    (shortened) and saves ``experiment1.npz`` there."""
    out = execute("experiment1", tmp_path, monkeypatch, FOOT_TELEOP_DURATION="2.0")
    assert "simulated experiment1 for 2.0 s" in out, out
    assert (tmp_path / "experiment1.npz").is_file()
    assert "max ZMP deviation:" in out


@pytest.mark.slow
def test_push_recovery_notebook(tmp_path, monkeypatch):
    out = execute("push_recovery", tmp_path, monkeypatch, FOOT_TELEOP_PUSH="CS,forward,20")
    assert "ankle bounds (N s):" in out and "CS forward" in out
    # 20 N s is well inside the ankle bound: survived with and without, and the ZMP comes back
    assert "CS forward 20.0 N s, stabilizer off: survived" in out, out
    assert "CS forward 20.0 N s, stabilizer on: survived" in out, out
    assert "this push is 0.66 x the ankle bound" in out, out
    # and its capture step section: 1.5 x the unstabilized limit, caught by a step
    assert "50.7 N s forward in CS, stabilizer on: stood" in out, out
    assert "no capture step" not in out, out
    # and the crossover section
    assert "20 N s lateral in LS, stabilizer on: stood; crossover: True" in out, out
