"""The ``foot-teleop`` command line. Thin: it parses arguments and calls the library.

``simulate`` runs a scenario; ``push`` pushes the waist once, without and with the
stabilizer, and reports both (``diagrams/push_recovery.py``); ``scenarios`` lists them;
``bench`` measures the closed loop's speed against the plant alone (``diagrams/bench.py``).

Exit codes: 0 success; 1 the robot fell (scenario ``fall`` criteria: waist below
``min_waist_height``, tilt beyond ``max_tilt_deg``, or a NaN in the state); 2 bad input;
3 an internal error (a bug: the traceback is printed). Ctrl-C stops a run early and still
writes the log and plot of what was simulated.
"""
from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

import numpy as np

#: diagrams.push_recovery.DIRECTIONS, named here so that the parser needs no pydrake import
PUSH_DIRECTIONS = ("forward", "lateral", "lateral_right")

EXIT_OK, EXIT_FELL, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="foot-teleop", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="run a scenario")
    sim.add_argument("scenario", help="a shipped scenario's name or a YAML file")
    sim.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    sim.add_argument("--log", metavar="FILE.npz", help="write the signals, sampled every 5 ms")
    sim.add_argument("--plot", metavar="FILE.png", help="draw ZMP, CoM and foot forces against time")
    sim.add_argument("--meshcat", action="store_true",
                     help="visualize in Meshcat (localhost) at real time and drive the robot live")
    sim.add_argument("--lcm", metavar="URL",
                     help="take the operator from a remote station over LCM at URL (channel "
                          "FOOT_TELEOP_JOYSTICK; see systems/operator/lcm_joystick.py), at real time")
    sim.add_argument("--quiet", action="store_true", help="no progress output")
    sim.add_argument("--method", choices=("full", "paper"),
                     help="full: every system as the scenario sets it; paper: the paper's method alone "
                          "(default: the scenario's method field)")
    push = sub.add_parser("push", help="push the waist once, with and without the stabilizer")
    push.add_argument("scenario", help="the stance: standing (CS), experiment1 (LS, its timeline cleared), "
                                       "another shipped name or a YAML file")
    push.add_argument("direction", choices=PUSH_DIRECTIONS,
                      help="forward +x, lateral +y (toward the left foot), lateral_right -y, in world axes")
    push.add_argument("impulse", type=float, help="N s (force x push duration), > 0")
    push.add_argument("--push-duration", type=float, default=0.1, metavar="S", help="s (default 0.1)")
    push.add_argument("--plot", metavar="FILE.png", help="draw the ZMP error of both runs")
    push.add_argument("--method", choices=("full", "paper"),
                      help="the stabilized run's method (default: the scenario's method field)")
    sub.add_parser("scenarios", help="list the shipped scenarios")
    bench = sub.add_parser("bench", help="real-time factor of each shipped scenario against its plant alone, "
                                         "and each controller's cost per tick")
    bench.add_argument("--duration", type=float, default=5.0, metavar="S",
                       help="simulated seconds of each run (default 5)")
    bench.add_argument("--scenarios", nargs="+", metavar="NAME",
                       help="shipped scenarios or YAML files to run (default: every shipped scenario)")
    bench.add_argument("--repeat", type=int, default=1, metavar="N",
                       help="run every scenario N times, in turn, and report each figure's best "
                            "(a shared machine's noise; default 1)")
    return p


def _fail(message: str) -> int:
    print(f"foot-teleop: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from diagrams.scenario import ScenarioError, load_scenario, shipped_scenarios

    if args.command == "scenarios":
        print("\n".join(shipped_scenarios()))
        return EXIT_OK
    if args.command == "bench":
        return _bench(args, shipped_scenarios())
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as e:
        return _fail(str(e))
    if getattr(args, "method", None):
        scenario.method = args.method
    if args.command == "push":
        for flag, value in (("impulse", args.impulse), ("--push-duration", args.push_duration)):
            if not (value > 0 and np.isfinite(value)):
                return _fail(f"{flag}: {value!r} is not allowed; must be a positive number")
    elif args.duration is not None and not (args.duration > 0 and np.isfinite(args.duration)):
        return _fail(f"--duration: {args.duration!r} is not allowed; must be a positive number of seconds")
    for flag, path, ext in (("--log", getattr(args, "log", None), ".npz"), ("--plot", args.plot, ".png")):
        if path is not None and not path.endswith(ext):
            return _fail(f"{flag}: {path!r} must end with {ext}")
        if path is not None and not Path(path).resolve().parent.is_dir():
            return _fail(f"{flag}: the folder of {path!r} does not exist")
    try:
        return _push(args, scenario) if args.command == "push" else _simulate(args, scenario)
    except Exception:  # a bug, not bad input: keep the traceback, but not exit code 1 (a fall)
        traceback.print_exc()
        return EXIT_INTERNAL


def _bench(args, shipped) -> int:
    from diagrams.scenario import ScenarioError, load_scenario
    if not (args.duration > 0 and np.isfinite(args.duration)):
        return _fail(f"--duration: {args.duration!r} is not allowed; must be a positive number of seconds")
    if args.repeat < 1:
        return _fail(f"--repeat: {args.repeat!r} is not allowed; must be a whole number of runs, at least 1")
    scenarios = {}
    for name in args.scenarios or shipped:
        try:
            scenarios[name] = load_scenario(name)
        except ScenarioError as e:
            return _fail(str(e))
    from diagrams.bench import bench_scenario, best_of, print_report
    runs = {name: [] for name in scenarios}
    for k in range(args.repeat):
        for name, scenario in scenarios.items():
            of = f" (run {k + 1} of {args.repeat})" if args.repeat > 1 else ""
            print(f"{name}: {args.duration:g} s full diagram, then the plant alone{of} ...",
                  file=sys.stderr, flush=True)
            runs[name].append(bench_scenario(name, args.duration, scenario))
    print_report([best_of(r) for r in runs.values()])
    return EXIT_OK


def _simulate(args, scenario) -> int:

    from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate, save_log
    meshcat = None
    if args.meshcat:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(host="localhost"))  # this machine only
        print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr)
    source = None
    if args.lcm:
        from pydrake.lcm import DrakeLcm
        from systems.operator.lcm_joystick import LcmJoystickSource
        try:
            source = LcmJoystickSource(DrakeLcm(args.lcm))
        except RuntimeError as e:
            return _fail(f"--lcm: {e}")
    try:
        station = MakeHumanoidDiagram(scenario, meshcat=meshcat, live=args.meshcat and source is None,
                                      operator_source=source)
    except ValueError as e:
        return _fail(str(e))
    duration = scenario.duration if args.duration is None else args.duration
    result = simulate(station, duration=duration, progress=not args.quiet and duration > 2.0,
                      realtime_rate=1.0 if meshcat is not None or source is not None else 0.0)
    if args.log:
        save_log(result.log, args.log)
    if args.plot:
        from diagrams.plotting import plot_log
        plot_log(result.log, args.plot, title=f"{args.scenario}: {scenario.description.strip()[:80]}", scenario_name=args.scenario)
    if result.interrupted:
        print(f"foot-teleop: interrupted at t = {result.log['t'][-1]:.2f} s", file=sys.stderr)
    if result.fell:
        print(f"foot-teleop: the robot fell at t = {result.log['t'][-1]:.2f} s: {result.fall_reason}",
              file=sys.stderr)
        return EXIT_FELL
    return EXIT_OK


def _push(args, scenario) -> int:
    """One push without and with the stabilizer: a line each; exit 1 if the stabilized robot fell."""
    import math
    from diagrams import push_recovery as pr
    from systems.stepping.capture_step import LANDED, CaptureStepState
    push = dict(push_duration=args.push_duration)
    end = 1.5 + args.push_duration
    bound = pr.ankle_strategy_bound(scenario, args.direction, push_duration=args.push_duration)
    print(f"{args.scenario}: {args.direction} waist push of {args.impulse:g} N s in {args.push_duration:g} s "
          f"({args.impulse / bound:.2f} x the ankle bound, {bound:.1f} N s)")
    results = {}
    for key, on in (("off", False), ("on", True)):
        ok, result = pr.survives(scenario, args.direction, args.impulse, stabilizer=on, **push)
        results[key] = result
        if not ok:
            line = f"fell at t = {result.log['t'][-1]:.2f} s ({result.fall_reason})"
        else:
            _, err = pr.zmp_error(result.log)
            rec = pr.zmp_recovery_time(result, end)
            back = f"back within 10 mm after {rec:.2f} s" if math.isfinite(rec) else "not back within 10 mm"
            line = f"stood; ZMP error up to {1e3 * np.nanmax(err):.0f} mm, {back}"
            step = result.log.get("capture_step_state")
            landed = [] if step is None else np.flatnonzero(step[:, CaptureStepState.column("phase")] == LANDED)
            if len(landed):
                last = CaptureStepState.from_vector(step[landed[-1]])
                moved = np.hypot(*(last.p_land[:2] - last.p_start[:2]))
                if last.follow == 2:
                    line += (f"; a crossover step, then a follow-up step with the {last.swing_side} foot "
                             f"({100 * moved:.0f} cm)")
                else:
                    kind = "a crossover step" if last.crossover else "a capture step"
                    line += f"; {kind} with the {last.swing_side} foot ({100 * moved:.0f} cm)"
        print(f"  stabilizer {key:3s}: {line}")
    if args.plot:
        pr.plot_zmp_error(scenario, args.direction, args.impulse, args.plot, **push)
        print(f"  plot: {args.plot}")
    return EXIT_FELL if results["on"].fell else EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
