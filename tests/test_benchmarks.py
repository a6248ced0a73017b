"""The benchmark scripts still run (a few ticks each; their numbers are not checked:
timing belongs in the benchmarks, never in a test)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("script, args", [("bench_stabilizer.py", ["--ticks", "3"]),
                                          ("bench_rmc.py", ["--ticks", "3"]),
                                          ("bench_simulation.py", ["--duration", "0.05"])])
def test_benchmark_runs(script, args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "median" in r.stdout or "real time" in r.stdout, r.stdout


def test_push_recovery_profile_table():
    """The push benchmark's second table (its bisections take minutes: only the table is
    run here) marks falls and capture steps and counts the survived pushes that met 1.5 s."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("bench_push", ROOT / "benchmarks" / "push_recovery.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    profile = [{"impulse": 20.0, "fell": False, "stepped": False, "recovery": 0.5},
               {"impulse": 40.0, "fell": False, "stepped": True, "recovery": 1.7},
               {"impulse": 60.0, "fell": False, "stepped": True, "recovery": float("inf"), "flight": 0.015},
               {"impulse": 80.0, "fell": True, "stepped": True, "recovery": float("inf")}]
    table = bench.format_profile([{"case": "CS", "direction": "forward", "profile": profile}],
                                 fractions=(0.25, 0.5, 0.75, 1.0))
    row = next(line for line in table.splitlines() if line.startswith("| CS"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2:6] == ["20: 0.50", "40: 1.70*", "60: inf* (15 ms off the ground)", "80: fell*"]
    assert cells[-4:] == ["1 of 3", "inf", "20.0", "40.0"]


def test_push_recovery_sweep_table():
    """The push benchmark's third table: up to which impulse every push of the grid is
    back within 1.5 s, that over the stabilizer-off maximum against 1.5, and the misses."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("bench_push", ROOT / "benchmarks" / "push_recovery.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    inf = float("inf")
    sweep = [{"impulse": 10.0, "fell": False, "stepped": False, "recovery": 0.6},
             {"impulse": 20.0, "fell": False, "stepped": True, "recovery": 1.2},
             {"impulse": 30.0, "fell": False, "stepped": True, "recovery": 1.6},
             {"impulse": 40.0, "fell": False, "stepped": True, "recovery": 1.1},
             {"impulse": 50.0, "fell": False, "stepped": True, "recovery": inf}]
    rows = [{"case": "CS", "direction": "forward", "off": 12.0, "on": 50.0, "sweep": sweep},
            {"case": "LS", "direction": "lateral", "off": 20.0, "on": 50.0, "sweep": sweep}]
    table = bench.format_sweep(rows, 10.0)
    cells = {line.split("|")[2].strip() + line.split("|")[1].strip(): [c.strip() for c in line.strip("|").split("|")]
             for line in table.splitlines() if line.startswith("| CS") or line.startswith("| LS")}
    cs, ls = cells["forwardCS"], cells["lateralLS"]
    assert cs[2:] == ["12.0", "18.0", "50.0", "5", "3 of 5", "20.0", "1.67", "yes", "30: 1.60, 50: not back",
                      "50.0", "0"]
    assert ls[3] == "30.0" and ls[7:10] == ["20.0", "1.00", "NO"]
