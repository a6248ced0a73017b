"""Operator fuzz campaign: random joystick timelines in closed loop, failures by cause.

Run: ``python benchmarks/fuzz_operator.py [--robot {humanoid,jvrc1}]
[--start {standing,experiment1,both}] [--count N] [--first-seed S] [--duration SEC]
[--workers N] [--out DIR]``.

For each start, runs seeds ``first_seed .. first_seed + count - 1`` of
``diagrams.operator_fuzz.random_timeline`` (``duration`` s each, in ``workers`` processes),
on ``robot`` from that robot's own start scenario (``standing``/``experiment1`` for the
project model, ``jvrc1_standing``/``jvrc1_experiment1`` for JVRC-1), checks every log
(``diagrams.operator_fuzz.find_failures``, with the robot's soles and joint limits) and
writes each failing timeline to ``DIR/<scenario>_seed<N>.yaml`` (replay: ``foot-teleop simulate DIR/<file>``).
Progress on stderr; on stdout a markdown table by cause per start (a timeline counts once
under every cause it shows), how many timelines reached single support and put a free
foot down, the total wall time and timelines per minute. Exit code 1 if any timeline failed.
"""
import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from diagrams.operator_fuzz import START_SCENARIOS, STARTS, cause_table, run_campaign, start_scenario  # noqa: E402


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", choices=tuple(START_SCENARIOS), default="humanoid",
                   help="the robot model (default humanoid, the project model)")
    p.add_argument("--start", choices=(*STARTS, "both"), default="both",
                   help="the scenario the timelines start from (default both)")
    p.add_argument("--count", type=int, default=200, help="timelines per start (default 200)")
    p.add_argument("--first-seed", type=int, default=0, help="the first seed (default 0)")
    p.add_argument("--duration", type=float, default=20.0, help="s simulated per timeline (default 20)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="processes (default: the machine's cores)")
    p.add_argument("--out", default="fuzz_failures", help="folder for the failing timelines (default fuzz_failures/)")
    p.add_argument("--logs", action="store_true", help="also save each failing timeline's log (.npz)")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.count < 1 or args.duration <= 0 or args.workers < 1:
        print("fuzz_operator: --count and --workers must be >= 1 and --duration > 0", file=sys.stderr)
        return 2
    starts = STARTS if args.start == "both" else (args.start,)
    seeds = range(args.first_seed, args.first_seed + args.count)
    t0 = time.perf_counter()
    done = [0]
    total = len(starts) * args.count

    def report(r):
        done[0] += 1
        what = ", ".join(f"{f.cause} at {f.t:.2f} s" for f in r.failures) or "clean"
        print(f"[{done[0]}/{total}] {start_scenario(r.start, args.robot)} seed {r.seed}: {what} ({r.wall_time:.1f} s; "
              f"{'single support' if r.reached_single_support else 'no single support'})",
              file=sys.stderr, flush=True)

    tables, failed = [], False
    for start in starts:
        results = run_campaign(seeds, start=start, duration=args.duration, workers=args.workers,
                               out_dir=args.out, save_logs=args.logs, progress=report, robot=args.robot)
        failed |= any(r.causes for r in results)
        single = sum(r.reached_single_support for r in results)
        down = sum(r.touched_down for r in results)
        wall = sum(r.wall_time for r in results) / len(results)
        tables.append(f"### {start_scenario(start, args.robot)}: {len(results)} timelines of {args.duration:g} s, seeds "
                      f"{seeds.start}-{seeds.stop - 1}\n\n{cause_table(results)}\n\n"
                      f"{single} of {len(results)} reached single support, {down} put a free foot "
                      f"down (LS -> LBS or RS -> RBS); "
                      f"{wall:.1f} s wall per timeline (in one process)")
    elapsed = time.perf_counter() - t0
    print("\n\n".join(tables))
    print(f"\ntotal wall time {elapsed:.0f} s with {args.workers} workers: "
          f"{60 * total / elapsed:.1f} timelines per minute; failing timelines in {args.out}/")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
