"""The speed benchmark (diagrams/bench.py, ``foot-teleop bench``)."""
import re
import time

import pytest

from diagrams.bench import BenchRow, TickTimer, best_of
from diagrams.cli import main


class _Context:
    def __init__(self, t):
        self._t = t

    def get_time(self):
        return self._t


def test_each_callback_is_charged_its_own_time_per_tick():
    timer = TickTimer(period=0.005)

    def inner(system, context):
        time.sleep(0.02)

    timed_inner = timer.wrap("inner", inner)

    def outer(system, context):
        time.sleep(0.01)
        timed_inner(system, context)

    timed_outer = timer.wrap("outer", outer)
    for tick in range(3):
        timed_outer(None, _Context(tick * 0.005))
        timed_inner(None, _Context(tick * 0.005 + 1e-9))  # a second call in the same tick adds up
    stats = timer.stats()
    assert 0.009e6 < stats["outer"][0] < 0.018e6, "the outer callback's own 10 ms, not the inner's"
    assert 0.039e6 < stats["inner"][0] < 0.06e6, "two 20 ms calls in one tick"
    assert stats["controller"][0] == pytest.approx(stats["outer"][0] + stats["inner"][0], rel=0.1)


def test_the_bench_command_ends_with_the_full_against_plant_line(capsys):
    assert main(["bench", "--duration", "0.05", "--scenarios", "standing"]) == 0
    out = capsys.readouterr().out
    last = out.strip().splitlines()[-1]
    m = re.fullmatch(r"standing: full diagram (\d+\.\d\d)x real time, plant alone (\d+\.\d\d)x, ratio (\d+\.\d\d)",
                     last)
    assert m, last
    full, plant, ratio = map(float, m.groups())
    assert plant > full > 0 and ratio == pytest.approx(full / plant, abs=0.01)
    for system in ("supervisor", "rmc generator", "stabilizer", "sensors", "controller"):
        assert re.search(rf"^{system}\s+\d+ /\s+\d+", out, re.M), system


def test_the_bench_command_refuses_bad_input(capsys):
    assert main(["bench", "--duration", "-1"]) == 2
    assert "--duration" in capsys.readouterr().err
    assert main(["bench", "--scenarios", "no_such_scenario"]) == 2


def test_repeated_runs_report_each_figures_best():
    slow = BenchRow("standing", full=1.2, plant=20.0, ticks={"stabilizer": (600.0, 900.0), "controller": (2000.0, 3000.0)})
    fast = BenchRow("standing", full=2.5, plant=18.0, ticks={"stabilizer": (300.0, 950.0), "controller": (1100.0, 2500.0)})
    best = best_of([slow, fast])
    assert (best.full, best.plant) == (2.5, 20.0)
    assert best.ticks == {"stabilizer": (300.0, 900.0), "controller": (1100.0, 2500.0)}
    assert best.ratio == pytest.approx(2.5 / 20.0) and best.spread == [2000.0, 1100.0]
    with pytest.raises(ValueError, match="one scenario"):
        best_of([slow, BenchRow("experiment1", 1.0, 10.0)])


def test_the_bench_command_repeats_each_scenario(capsys):
    assert main(["bench", "--duration", "0.02", "--scenarios", "standing", "--repeat", "2"]) == 0
    captured = capsys.readouterr()
    assert captured.err.count("standing: 0.02 s full diagram") == 2
    assert re.match(r"best of 2 runs for each figure; the runs' controller medians \(µs\): standing \d+, \d+\n",
                    captured.out), captured.out
    assert main(["bench", "--repeat", "0"]) == 2
    assert "--repeat" in capsys.readouterr().err
