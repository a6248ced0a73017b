"""The ``foot-teleop`` command line. Thin: it parses arguments and calls the library.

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
                          "FOOT_TELEOP_JOYSTICK; see systems/lcm_joystick.py), at real time")
    sim.add_argument("--quiet", action="store_true", help="no progress output")
    sub.add_parser("scenarios", help="list the shipped scenarios")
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
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as e:
        return _fail(str(e))
    if args.duration is not None and not (args.duration > 0 and np.isfinite(args.duration)):
        return _fail(f"--duration: {args.duration!r} is not allowed; must be a positive number of seconds")
    for flag, path, ext in (("--log", args.log, ".npz"), ("--plot", args.plot, ".png")):
        if path is not None and not path.endswith(ext):
            return _fail(f"{flag}: {path!r} must end with {ext}")
        if path is not None and not Path(path).resolve().parent.is_dir():
            return _fail(f"{flag}: the folder of {path!r} does not exist")
    try:
        return _simulate(args, scenario)
    except Exception:  # a bug, not bad input: keep the traceback, but not exit code 1 (a fall)
        traceback.print_exc()
        return EXIT_INTERNAL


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
        from systems.lcm_joystick import LcmJoystickSource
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


if __name__ == "__main__":
    sys.exit(main())
