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
