"""How fast the closed loop runs: the full diagram against the plant alone, and each
controller's cost per 5 ms tick (``foot-teleop bench``).

For each scenario, :func:`bench_scenario` runs

* the **full diagram** (operator, supervisor, RMC, stabilizer, sensors, plant, loggers)
  for ``duration`` s, with each controller's per-tick callbacks timed
  (:class:`TickTimer`);
* then, in the same process, the **plant alone** (the same plant and contact, its PD
  actuators held at the initial posture, no Python system) for as long,

and reports both real-time factors, their ratio and each system's median and 99th
percentile wall time per tick (µs). A system's time is its own: a callback that
evaluates another system's output (the supervisor reading the sensors' measurement, say)
is charged only for its own work, the sensors for theirs. ``controller`` is the sum over
the controllers on each tick (everything but the plant and the loggers).

A shared machine's noise slows some runs down by up to 2 ×; :func:`best_of` combines a
scenario's repeated runs (``foot-teleop bench --repeat N``) into their best figures.
"""
from __future__ import annotations

import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.humanoid_diagram import CONTROL_PERIOD, MakeHumanoidDiagram, simulate
from diagrams.scenario import Scenario, load_scenario

#: (label, module, class, method name) of every per-tick callback of the controllers (a
#: system's output and cache calculations are charged to it, also when another system's
#: update evaluates them)
TIMED_CALLBACKS = (
    ("input device", "systems.operator.input_device", "InputDevice", "_update"),
    ("supervisor", "systems.supervision.foot_state_supervisor", "FootStateSupervisor", "_update"),
    ("rmc generator", "systems.motion.rmc_motion_generator", "RmcMotionGenerator", "_update"),
    ("rmc kinematics", "systems.motion.rmc_motion_generator", "RmcMotionGenerator", "_calc_kinematics"),
    ("stabilizer", "systems.balance.stabilizer", "Stabilizer", "_update"),
    ("stabilizer", "systems.balance.stabilizer", "Stabilizer", "_calc_laws"),
    ("step reflex", "systems.stepping.step_reflex_system", "StepReflexSystem", "_calc_plan"),
    ("step reflex", "systems.stepping.step_reflex_system", "StepReflexSystem", "_calc_command"),
    ("step reflex", "systems.stepping.step_reflex_system", "StepReflexSystem", "_update"),
    ("sensors", "systems.sensing.foot_sensors", "FootSensors", "_calc_measurement"),
)


class TickTimer:
    """Wall time of wrapped callbacks, each charged its own time (nested timed calls are
    subtracted), summed per control tick (the callback's context time over ``period``)."""

    def __init__(self, period: float = CONTROL_PERIOD):
        self._period = period
        self._stack: list[float] = []
        self.per_tick: dict[str, dict[int, float]] = defaultdict(lambda: defaultdict(float))

    def wrap(self, name: str, fn):
        def timed(system, context, *args):
            self._stack.append(0.0)
            start = time.perf_counter()
            try:
                return fn(system, context, *args)
            finally:
                elapsed = time.perf_counter() - start
                nested = self._stack.pop()
                if self._stack:
                    self._stack[-1] += elapsed
                tick = int(round(context.get_time() / self._period))
                self.per_tick[name][tick] += elapsed - nested
        return timed

    def stats(self) -> dict[str, tuple[float, float]]:
        """name -> (median, 99th percentile) µs per tick; ``controller`` is their sum."""
        out = {}
        ticks = sorted(set().union(*(d.keys() for d in self.per_tick.values()))) if self.per_tick else []
        total = np.zeros(len(ticks))
        for name, by_tick in self.per_tick.items():
            us = np.array([by_tick.get(k, 0.0) for k in ticks]) * 1e6
            total += us
            out[name] = (float(np.median(us)), float(np.percentile(us, 99)))
        if ticks:
            out["controller"] = (float(np.median(total)), float(np.percentile(total, 99)))
        return out


def _timed_station(scenario: Scenario, timer: TickTimer):
    """The scenario's diagram with the controllers' callbacks timed by ``timer`` (the
    classes are patched while the diagram is built, then restored)."""
    import importlib
    saved = []
    for name, module, cls_name, method in TIMED_CALLBACKS:
        cls = getattr(importlib.import_module(module), cls_name)
        saved.append((cls, method, cls.__dict__[method]))
        setattr(cls, method, timer.wrap(name, cls.__dict__[method]))
    try:
        return MakeHumanoidDiagram(scenario)
    finally:
        for cls, method, original in saved:
            setattr(cls, method, original)


def plant_alone_rate(scenario: Scenario, duration: float) -> float:
    """Real-time factor of the scenario's plant with constant PD targets and nothing else."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from diagrams import humanoid_diagram as hd
    from models.robot_description import robot_description
    from systems.humanoid_model import add_humanoid
    robot = robot_description(scenario.robot)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(scenario.plant, builder)
    instance = add_humanoid(plant, robot=robot)
    hd._add_ground(plant, scenario.ground_tilt_deg)
    hd._set_pd_gains(plant, scenario, robot)
    plant.Finalize()
    q0 = hd.initial_positions(plant, scenario, robot)
    plant.SetDefaultPositions(q0)
    hold = builder.AddSystem(ConstantVectorSource(np.r_[q0[7:], np.zeros(plant.num_actuators())]))
    builder.Connect(hold.get_output_port(), plant.get_desired_state_input_port(instance))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return duration / (time.perf_counter() - start)


@dataclass
class BenchRow:
    """One scenario's measurement: real-time factors and per-tick costs (µs)."""
    scenario: str
    full: float                 # x real time, the full diagram
    plant: float                # x real time, the plant alone
    ticks: dict = field(default_factory=dict)  # system -> (median, p99) µs per tick
    spread: list = field(default_factory=list)  # best_of: each run's controller median (µs)

    @property
    def ratio(self) -> float:
        return self.full / self.plant


def bench_scenario(name: str, duration: float, scenario: Scenario | None = None) -> BenchRow:
    """Runs ``scenario`` (default: the one ``name`` loads) for ``duration`` s, timed, then
    its plant alone as long."""
    scenario = load_scenario(name) if scenario is None else scenario
    timer = TickTimer()
    result = simulate(_timed_station(scenario, timer), duration=duration, stop_on_fall=False)
    return BenchRow(name, result.realtime_factor, plant_alone_rate(scenario, duration), timer.stats())


def best_of(runs: list[BenchRow]) -> BenchRow:
    """One scenario's repeated runs as one row, each figure the best of them: the highest
    real-time factors and the lowest per-tick median and p99 of each system (a shared
    machine's noise only ever slows a run down). The ratio is then best full over best
    plant, and ``spread`` holds every run's controller median (µs)."""
    if not runs or len({r.scenario for r in runs}) != 1:
        raise ValueError("best_of: runs of one scenario, at least one")
    systems = dict.fromkeys(k for r in runs for k in r.ticks)
    ticks = {k: (min(r.ticks[k][0] for r in runs if k in r.ticks), min(r.ticks[k][1] for r in runs if k in r.ticks))
             for k in systems}
    return BenchRow(runs[0].scenario, max(r.full for r in runs), max(r.plant for r in runs), ticks,
                    spread=[r.ticks["controller"][0] for r in runs if "controller" in r.ticks])


def print_report(rows: list[BenchRow], out=None) -> None:
    """The table, then the last line for ``experiment2`` (the last row without it), to
    ``out`` (default stdout). Rows from :func:`best_of` say so, with their runs' spread."""
    out = sys.stdout if out is None else out
    repeats = max(len(r.spread) for r in rows)
    if repeats > 1:
        print(f"best of {repeats} runs for each figure; the runs' controller medians (µs): "
              + "; ".join(f"{r.scenario} " + ", ".join(f"{x:.0f}" for x in r.spread) for r in rows), file=out)
    print(f"{'scenario':<13} {'full (x rt)':>11} {'plant (x rt)':>12} {'ratio':>6}", file=out)
    for r in rows:
        print(f"{r.scenario:<13} {r.full:>11.2f} {r.plant:>12.2f} {r.ratio:>6.2f}", file=out)
    systems = list(dict.fromkeys(label for label, *_ in TIMED_CALLBACKS)) + ["controller"]
    print("\nper 5 ms tick, median / p99 (µs)", file=out)
    print(f"{'system':<15}" + "".join(f"{r.scenario:>20}" for r in rows), file=out)
    for system in systems:
        cells = [r.ticks.get(system) for r in rows]
        print(f"{system:<15}" + "".join(f"{'-':>20}" if c is None else f"{c[0]:>11.0f} / {c[1]:>6.0f}"
                                          for c in cells), file=out)
    last = next((r for r in rows if r.scenario == "experiment2"), rows[-1])
    prefix = "" if last.scenario == "experiment2" else f"{last.scenario}: "
    print(f"\n{prefix}full diagram {last.full:.2f}x real time, plant alone {last.plant:.2f}x, "
          f"ratio {last.ratio:.2f}", file=out)
