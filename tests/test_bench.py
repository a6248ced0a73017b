"""The speed benchmark (diagrams/bench.py, ``foot-teleop bench``)."""
import re
import time

import pytest

from diagrams.bench import TickTimer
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
