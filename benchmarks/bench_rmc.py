"""Benchmark of the RMC motion generator: per-tick cost against the 5 ms control period.

Run: ``PYTHONPATH=. python benchmarks/bench_rmc.py [--ticks 2000]``. Prints median and
99th percentile (µs) of: the generator's full tick (the LeafSystem's periodic discrete
update in a Simulator: input evaluation, solve, integration, state write), the RMC solve
alone, ``step`` (solve + integrate) and the centroidal momentum matrix; with a free right
foot and a moving CoM reference so that every term is exercised.
"""
import argparse

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.humanoid_diagram import initial_positions
from diagrams.scenario import RmcConfig, Scenario
from systems.humanoid_model import make_reference_plant
from systems.operator.joystick import twist_slice
from systems.motion.rmc import ResolvedMomentumControl
from systems.motion.rmc_motion_generator import RmcMotionGenerator

from timing import print_table, time_calls as _time, time_simulator_ticks  # noqa: E402  (sibling module)

PERIOD = 0.005


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000)
    n = parser.parse_args().ticks

    plant = make_reference_plant()
    q0 = initial_positions(plant, Scenario())
    twists = np.zeros(36)
    twists[twist_slice("right_foot")] = [0.0, 0.0, 0.05, 0.02, 0.0, 0.01]
    twists[twist_slice("right_hand")] = [0.0, 0.1, 0.0, 0.01, 0.0, 0.0]

    rmc = ResolvedMomentumControl.from_config(plant, RmcConfig())
    r_ref = rmc.centroidal_momentum_matrix(q0)[1] + [0.0, 0.05, 0.0]

    # The full tick, in a Simulator with constant sources (one tick per AdvanceTo).
    builder = DiagramBuilder()
    gen = builder.AddSystem(RmcMotionGenerator(RmcConfig(), q0, PERIOD))
    for port, value in ((gen.get_target_twists_input_port(), twists), (gen.get_r_ref_input_port(), r_ref),
                        (gen.get_support_feet_input_port(), np.array([1.0, 0.0]))):
        builder.Connect(builder.AddSystem(ConstantVectorSource(value)).get_output_port(), port)
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.Initialize()
    tick = time_simulator_ticks(sim, n, PERIOD)

    # The math alone, on a fixed configuration (the one the generator reached).
    q = gen.reference_positions(gen.GetMyContextFromRoot(sim.get_context()))
    solve = _time(lambda: rmc.solve(q, twists, r_ref, True, False), n)
    step = _time(lambda: rmc.step(q, twists, r_ref, True, False, PERIOD), n)
    cmm = _time(lambda: rmc.centroidal_momentum_matrix(q), n)

    med = print_table("RMC motion generator", [
        ("full tick (Simulator, LeafSystem)", tick), ("step (solve + integrate)", step),
        ("solve (eqs. 2, 3, 5)", solve), ("centroidal momentum matrix", cmm)], PERIOD)
    print(f"full tick median: {med:.0f} us = {100 * med / (PERIOD * 1e6):.1f} % of the period "
          f"(target < 250 us: {'met' if med < 250 else 'NOT met'})")


if __name__ == "__main__":
    main()
