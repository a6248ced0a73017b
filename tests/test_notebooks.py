"""The notebooks run top to bottom (kernel ``python3``) and print the paper's criteria,
which the tests read back and check against the paper's numbers.

Logs are made here through the library, in a tmp dir that is also the notebooks'
working dir.
"""
import re
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

from diagrams.humanoid_diagram import MakeHumanoidDiagram, save_log, simulate  # noqa: E402
from diagrams.scenario import load_scenario  # noqa: E402

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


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
    run_scenario("experiment1", d / "e1.npz")
    run_scenario("experiment2", d / "e2.npz")
    return d


def number(pattern: str, text: str) -> float:
    """The number the notebook printed where ``pattern``'s group is (fails if absent)."""
    m = re.search(pattern, text)
    assert m, f"{pattern!r} not in the notebook's output:\n{text}"
    return float(m.group(1))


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
    """Experiment 1's numbers as the notebook prints them: the right foot travels at
    least 10 cm each way along x in LS, the ZMP stays within 15 mm of its start."""
    out = execute("experiment1", tmp_path, monkeypatch, logs / "e1.npz")
    assert f"loaded {logs / 'e1.npz'}" in out
    lo = number(r"foot x travel: [\d.]+ cm \(([+-][\d.]+) \.\.", out)
    hi = number(r"foot x travel: [\d.]+ cm \([+-][\d.]+ \.\. ([+-][\d.]+) cm", out)
    assert lo <= -10.0 and hi >= 10.0, (lo, hi)
    assert number(r"max ZMP deviation: ([\d.]+) mm", out) < 15.0
    assert "within the ±15 mm band: yes" in out


@pytest.mark.slow
def test_experiment2_notebook(logs, tmp_path, monkeypatch):
    """Experiment 2's numbers as the notebook prints them: LBS->LS at 16 +- 1.5 s, a lift
    of at least 3 cm with the ZMP inside the left sole, touchdown and back to CS."""
    out = execute("experiment2", tmp_path, monkeypatch, logs / "e2.npz")
    assert f"loaded {logs / 'e2.npz'}" in out
    assert number(r"LBS->LS at t = ([\d.]+) s", out) == pytest.approx(16.0, abs=1.5)
    assert number(r"max right-foot lift: ([\d.]+) mm", out) >= 30.0
    assert "ZMP inside the left sole's polygon after LBS->LS: yes" in out
    changes = out[out.index("support state changes:"):].splitlines()[0]
    assert re.search(r"LS->LBS at [\d.]+ s", changes) and changes.rstrip().split(", ")[-1].startswith("LBS->CS"), changes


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
