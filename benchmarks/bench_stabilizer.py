"""Benchmark of the Stabilizer: per-tick cost against the 5 ms control period.

Run: ``PYTHONPATH=. python benchmarks/bench_stabilizer.py [--ticks 2000]``. Prints median and
99th percentile (µs) of: the Stabilizer's full tick in a Simulator that holds only that
system (the laws, without a step reflex), its inputs fixed (one periodic discrete update per AdvanceTo: port evaluation,
forward kinematics of the reference soles, the laws, both legs' IK, state write); the
discrete update alone (``EvalUniquePeriodicDiscreteUpdate``; the system declares no forced
update, so ``CalcForcedDiscreteVariableUpdate`` would not run it); the laws' ``step``
alone; the capture step's idle check (``capture_step.update``: capture point against the
support polygon); and one leg's ``leg_ik``. The inputs are the standing stance with every law
active in double support: the IMU pitched and rolled, the ZMP off its reference, the
soles pressed off their centres, the reference ZMP toward the left sole.
"""
import argparse
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import Simulator

from diagrams.humanoid_diagram import initial_positions
from diagrams.scenario import load_scenario
from systems.humanoid_model import ANKLE_HEIGHT, NUM_JOINTS, SOLE_FRAMES, make_reference_plant, sole_center
from systems.stepping import capture_step
from systems.stepping.capture_step import CaptureStepState
from systems.balance.leg_ik import leg_ik
from systems.balance.stabilizer import Stabilizer
from systems.sensing.foot_sensors import Measurement
from systems.balance.stabilizer_laws import SIDES, StabilizerGains, StabilizerInputs, StabilizerState, modified_poses, step

from timing import print_table, time_calls as _time, time_simulator_ticks  # noqa: E402  (sibling module)

PERIOD = 0.005


def _inputs(plant, q0):
    """Port values: the standing reference with every law driven (see the module docstring)."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    X_WS = {s: plant.GetFrameByName(SOLE_FRAMES[s]).CalcPoseInWorld(context) for s in SIDES}
    centre = {s: X_WS[s].multiply(np.r_[sole_center(s), 0.0]) for s in SIDES}
    weight = plant.CalcTotalMass(context) * 9.81
    f = {"left": 0.45 * weight, "right": 0.55 * weight}
    cop = {"left": centre["left"] + [0.03, 0.01, 0.0], "right": centre["right"] + [-0.02, -0.01, 0.0]}
    wrench = {s: np.r_[np.cross(cop[s] - X_WS[s].translation(), [0.0, 0.0, f[s]]), 0.0, 0.0, f[s]]
              for s in SIDES}
    zmp = (f["left"] * cop["left"][:2] + f["right"] * cop["right"][:2]) / weight
    X_WB = plant.GetBodyByName("waist").EvalPoseInWorld(context)
    rpy_ref = RollPitchYaw(X_WB.rotation()).vector()
    return {"p_waist": X_WB.translation(), "com": plant.CalcCenterOfMassPositionInWorld(context),
            "com_velocity": np.zeros(3),
            "q_ref": q0[7:], "v_ref": np.zeros(NUM_JOINTS), "base_pose_ref": q0[:7], "waist_rpy_ref": rpy_ref,
            "zmp_ref": 0.7 * centre["left"][:2] + 0.3 * centre["right"][:2], "support_feet": np.array([1.0, 1.0]),
            "wrench_l": wrench["left"], "wrench_r": wrench["right"], "zmp": zmp,
            "waist_rpy": rpy_ref + [0.01, 0.02, 0.0], "waist_angular_velocity": np.array([0.05, -0.05, 0.0])}, X_WS


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000)
    n = parser.parse_args().ticks

    plant = make_reference_plant()
    q0 = initial_positions(plant, load_scenario("standing"))
    values, X_WS = _inputs(plant, q0)
    gains = StabilizerGains()

    # The full tick: a Simulator of the Stabilizer alone, inputs fixed (one tick per AdvanceTo).
    stab = Stabilizer(gains, q0, PERIOD)
    sim = Simulator(stab)
    context = sim.get_mutable_context()
    for name, value in values.items():
        if name not in Measurement.PORT_NAMES:
            stab.GetInputPort(name).FixValue(context, np.asarray(value, float))
    stab.GetInputPort("measurement").FixValue(context, AbstractValue.Make(Measurement.from_port_values(values)))
    sim.Initialize()
    tick = time_simulator_ticks(sim, n, PERIOD)

    # The discrete update alone, on the state the Simulator reached. Its result is cached
    # in the context, so the time is moved (untimed) before each call to invalidate it.
    update = []
    t = context.get_time()
    for k in range(n):
        context.SetTime(t + 1e-9 * (k + 1))
        t0 = time.perf_counter()
        stab.EvalUniquePeriodicDiscreteUpdate(context)
        update.append(time.perf_counter() - t0)

    # The laws alone, on the same inputs and state.
    state = StabilizerState.from_vector(context.get_discrete_state(0).get_value().copy())
    inp = StabilizerInputs(
        zmp_ref=values["zmp_ref"], waist_rpy_ref=values["waist_rpy_ref"], support={s: True for s in SIDES},
        wrench={"left": values["wrench_l"], "right": values["wrench_r"]}, zmp=values["zmp"],
        waist_rpy=values["waist_rpy"], waist_rate=values["waist_angular_velocity"],
        R_WS={s: X_WS[s].rotation().matrix() for s in SIDES}, p_WS={s: X_WS[s].translation() for s in SIDES})
    laws = _time(lambda: step(gains, state, inp, PERIOD), n)
    idle = CaptureStepState()
    capture = _time(lambda: capture_step.update(gains, idle, inp, values["com"], values["com_velocity"], PERIOD), n)

    # One leg's IK, on the modified poses of that state.
    R_WB = np.eye(3)
    p_B, R_B, soles = modified_poses(state, q0[4:7], R_WB, inp.p_WS, inp.R_WS, ANKLE_HEIGHT)
    ik = _time(lambda: leg_ik("left", p_B, R_B, *soles["left"]), n)

    med = print_table("Stabilizer", [
        ("full tick (Simulator, LeafSystem)", tick), ("discrete update (Eval...Update)", update),
        ("laws: step (all four laws)", laws), ("capture step: idle check", capture),
        ("leg_ik (one leg)", ik)], PERIOD)
    # No target is set for the stabilizer; the RMC generator's 250 us is shown for scale.
    print(f"full tick median: {med:.0f} us = {100 * med / (PERIOD * 1e6):.1f} % of the 5 ms period "
          f"(the RMC generator's target, 250 us, for scale: {'below' if med < 250 else 'above'})")


if __name__ == "__main__":
    main()
