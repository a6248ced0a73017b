"""Benchmark of whole runs: simulated seconds per wall second, for each shipped scenario.

Run: ``python benchmarks/bench_simulation.py [--duration 5]``. Prints, per scenario, the
real-time factor of the full diagram (operator, supervisor, RMC, stabilizer, sensors,
plant, loggers) and of the plant alone (the same plant and contact, its PD actuators held
at the initial posture, no Python system), so that the controllers' overhead shows.
"""
import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.scenario import load_scenario, shipped_scenarios


def plant_alone_rate(scenario, duration):
    """Real-time factor of the scenario's plant with constant PD targets and nothing else."""
    from diagrams import humanoid_diagram as hd
    from pydrake.multibody.plant import AddMultibodyPlant
    from systems.humanoid_model import add_humanoid
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(scenario.plant, builder)
    instance = add_humanoid(plant)
    hd._add_ground(plant, scenario.ground_tilt_deg)
    hd._set_pd_gains(plant, scenario)
    plant.Finalize()
    q0 = hd.initial_positions(plant, scenario)
    plant.SetDefaultPositions(q0)
    hold = builder.AddSystem(ConstantVectorSource(np.r_[q0[7:], np.zeros(30)]))
    builder.Connect(hold.get_output_port(), plant.get_desired_state_input_port(instance))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return duration / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run")
    args = parser.parse_args()
    print(f"{'scenario':<14} {'full diagram (x real time)':>28} {'plant alone (x real time)':>27} "
          f"{'ms wall per 5 ms tick':>22}")
    for name in shipped_scenarios():
        scenario = load_scenario(name)
        result = simulate(MakeHumanoidDiagram(scenario), duration=args.duration, stop_on_fall=False)
        alone = plant_alone_rate(scenario, args.duration)
        per_tick = 5.0 / result.realtime_factor
        print(f"{name:<14} {result.realtime_factor:>28.2f} {alone:>27.2f} {per_tick:>22.2f}")


if __name__ == "__main__":
    main()
