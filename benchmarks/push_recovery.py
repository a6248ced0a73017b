"""Push recovery benchmark: the largest waist push survived with and without the stabilizer.

Run: ``python benchmarks/push_recovery.py [--cases CS LS] [--iterations N] [--hi 120] [--plot FILE.png] [--slope DEG] [--no-profile] [--profile-plot FILE.png] [--sweep STEP [--sweep-plot FILE.png]] [--workers N]``.

For double support (CS, ``standing``) and single support (LS, ``experiment1`` standing
still), forward (+x) and lateral (+y) 0.1 s pushes on the waist at t = 1.5 s, 3 s of
settling: bisects the largest impulse survived (resolution hi / 2**N N s) without and
with the stabilizer, checks the ratio against the 1.5 target, sets both beside the
ankle-strategy bound of the linear inverted pendulum, and measures the ZMP's
recovery (back within 10 mm of the static reference, com_ref's ground projection, for
good) after a push at 80 % of the stabilized maximum, against 1.5 s. Progress goes to
stderr, the table to stdout. With ``--plot``, also plots the ZMP error of a forward CS
push at 80 % of the stabilizer-off maximum, with and without the stabilizer. With
``--slope DEG``, also CS on ground rolled by DEG degrees, where the soles must be laid on
the slope by the stabilizer's foot adjustment (pushed at t = 4 s, once they lie on it).
Then, unless ``--no-profile``, a second table: the recovery after pushes at 30-100 % of
each stabilized maximum (the issue asks it "after a push that it survives"). With
``--sweep STEP``, a third table: the same on a grid of every STEP N s from 30 % of each
maximum up to it, and the largest impulse up to which every push of the grid is back
within 1.5 s, set against the stabilizer-off maximum (the pushes the unstabilized robot
survives, times 1.5). ``--workers N`` runs the profile's and the sweep's pushes in N
processes (default: the machine's cores).
"""
import argparse
import math
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from diagrams.push_recovery import (CASES, PROFILE_FRACTIONS, RATIO_TARGET, RECOVERY_TARGET,  # noqa: E402
                                    plot_zmp_error, push_table, recovery_profile, recovery_sweep, sloped,
                                    summarize_profile, sweep_impulses)


SLOPE_PUSH_START = 4.0  # s


def markdown_rows(header, lines) -> list[str]:
    """A markdown table's lines: ``header`` and each of ``lines`` (lists of cells), padded
    to their columns' widths."""
    widths = [max(len(h), *(len(l[i]) for l in lines)) for i, h in enumerate(header)]
    fmt = lambda cells: "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return [fmt(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [fmt(l) for l in lines]


def format_table(rows, resolution) -> str:
    header = ["case", "direction", "max impulse off (N s)", "paper's method (N s)", "on (N s)", "ratio on/off",
              "target", "met?", "ankle bound (N s)", "target / bound",
              f"ZMP recovery (s) within {RECOVERY_TARGET} s?"]
    lines = []
    for r in rows:
        rec = f"{r['recovery']:.2f}" if math.isfinite(r["recovery"]) else "inf"
        lines.append([r["case"], r["direction"], f"{r['off']:.1f}", f"{r['paper']:.1f}", f"{r['on']:.1f}",
                      f"{r['ratio']:.2f}", f"{RATIO_TARGET}", "yes" if r["met"] else "NO",
                      f"{r['bound']:.1f}", f"{RATIO_TARGET * r['off'] / r['bound']:.2f}",
                      f"{rec} at {r['recovery_impulse']:.1f} N s: {'yes' if r['recovery_met'] else 'NO'}"])
    out = markdown_rows(header, lines)
    out.append(f"\nimpulse resolution {resolution:.3f} N s (bisection over [0, hi]); push 0.1 s on the "
               f"waist at t = 1.5 s, 3 s settling; recovery measured with the stabilizer at 80 % of its maximum."
               "\nankle bound: the largest impulse a linear inverted pendulum survives with its ZMP on the "
               "polygon's edge from the first instant (diagrams.push_recovery.lip_push_bound); "
               "target / bound > 1 asks for more than any controller without a step or angular momentum can give."
               + ("" if not any("slope" in r["case"] for r in rows) else
                  f"\nslope rows: pushed at t = {SLOPE_PUSH_START} s, once the soles lie on the slope."))
    return "\n".join(out)


def format_profile(rows, fractions=PROFILE_FRACTIONS) -> str:
    """The recovery after every push of each row's ``profile`` (at ``fractions`` of its
    maximum), one row per case."""
    header = ["case", "direction"] + [f"{f:.0%}" for f in fractions] + \
             [f"survived pushes back within {RECOVERY_TARGET} s", "worst (s)", "all met up to (N s)",
              "no flight up to (N s)"]
    lines = []
    for r in rows:
        cells = []
        for p in r["profile"]:
            cell = "fell" if p["fell"] else ("inf" if not math.isfinite(p["recovery"]) else f"{p['recovery']:.2f}")
            flight = f" ({1000 * p['flight']:.0f} ms off the ground)" if p.get("flight", 0.0) > 0.0 else ""
            cells.append(f"{p['impulse']:.0f}: {cell}{'*' if p['stepped'] else ''}{flight}")
        summary = summarize_profile(r["profile"])
        lines.append([r["case"], r["direction"]] + cells +
                     [f"{summary['met']} of {summary['survived']}",
                      "inf" if not math.isfinite(summary["worst"]) else f"{summary['worst']:.2f}",
                      f"{summary['met_up_to']:.1f}", f"{summary['grounded_up_to']:.1f}"])
    out = markdown_rows(header, lines)
    out.append("\nZMP recovery (s after the push's end, within 10 mm for good) with the stabilizer at each "
               "fraction of its maximum ('impulse N s: seconds'; * a capture step was taken; 'off the "
               "ground': how long both soles carried less than 5 N).")
    return "\n".join(out)


def format_sweep(rows, step) -> str:
    """Each row's ``sweep`` (a :func:`recovery_sweep` on :func:`sweep_impulses`): up to
    which impulse every push of the grid is back within the target, against 1.5 x off."""
    header = ["case", "direction", "off (N s)", f"{RATIO_TARGET} x off", "on (N s)", "pushes",
              f"back within {RECOVERY_TARGET} s", "all back up to (N s)", "/ off", f">= {RATIO_TARGET} x off?",
              "misses (N s: s)", "no flight up to (N s)", "pushes with a flight"]
    lines = []
    for r in rows:
        summary = summarize_profile(r["sweep"])
        misses = [p for p in r["sweep"] if p["fell"] or p["recovery"] > RECOVERY_TARGET]
        text = ", ".join(f"{p['impulse']:g}: " + ("fell" if p["fell"] else
                         ("not back" if not math.isfinite(p["recovery"]) else f"{p['recovery']:.2f}"))
                         for p in misses) or "none"
        up_to = summary["met_up_to"]
        lines.append([r["case"], r["direction"], f"{r['off']:.1f}", f"{RATIO_TARGET * r['off']:.1f}",
                      f"{r['on']:.1f}", str(len(r["sweep"])), f"{summary['met']} of {summary['survived']}",
                      f"{up_to:.1f}", f"{up_to / r['off']:.2f}" if r["off"] > 0 else "inf",
                      "yes" if up_to >= RATIO_TARGET * r["off"] else "NO", text,
                      f"{summary['grounded_up_to']:.1f}", str(summary["flights"])])
    out = markdown_rows(header, lines)
    out.append(f"\nEvery {step:g} N s from 30 % of each stabilized maximum up to it, stabilizer on; "
               f"'all back up to': the largest impulse up to which every push of the grid is survived "
               f"and its ZMP back within 10 mm within {RECOVERY_TARGET} s (the misses above it are listed "
               f"too); '/ off': that impulse over the largest the robot survives without the stabilizer.")
    return "\n".join(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=7, help="bisection steps (default 7)")
    parser.add_argument("--hi", type=float, default=120.0,
                        help="upper end of the bisection (N s; 80 N s was survived in four cases)")
    parser.add_argument("--plot", type=Path, default=None, help="PNG of the ZMP error for a forward CS push")
    parser.add_argument("--slope", type=float, default=None, metavar="DEG",
                        help="also CS on ground rolled by DEG degrees (a lateral slope)")
    parser.add_argument("--no-profile", action="store_true",
                        help="skip the recovery after pushes at 30-100 %% of each maximum")
    parser.add_argument("--profile-plot", type=Path, default=None,
                        help="PNG of that recovery profile (recovery time against the push)")
    parser.add_argument("--sweep", type=float, default=None, metavar="STEP",
                        help="also push every STEP N s from 30 %% of each maximum up to it (a third table)")
    parser.add_argument("--sweep-plot", type=Path, default=None, help="PNG of that sweep (needs --sweep)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                        help="processes for the profile's and the sweep's pushes (default: the cores)")
    parser.add_argument("--cases", nargs="*", choices=list(CASES), default=list(CASES),
                        help="the level-ground cases to run (default: all; none with --slope: the slope alone)")
    args = parser.parse_args()
    if args.plot is not None and "CS" not in args.cases:
        parser.error("--plot draws a CS push: add CS to --cases")
    if args.sweep is not None and args.sweep <= 0:
        parser.error(f"--sweep {args.sweep:g}: the grid's step must be > 0 N s")
    if args.sweep_plot is not None and args.sweep is None:
        parser.error("--sweep-plot draws the sweep: add --sweep STEP")
    if args.workers < 1:
        parser.error(f"--workers {args.workers}: at least 1")
    if not args.cases and args.slope is None:
        parser.error("nothing to run: give --cases CS and/or LS, or --slope DEG")

    cases = {case: CASES[case] for case in args.cases}
    bases = {case: (base, {}) for case, base in cases.items()}
    rows = push_table(iterations=args.iterations, progress=True, hi=args.hi, cases=cases) if cases else []
    if args.slope is not None:
        # the level-started soles take about 3 s to be laid on the slope: push at 4 s
        name = f"CS {args.slope:g} deg slope"
        bases[name] = (sloped("standing", args.slope), {"push_start": SLOPE_PUSH_START})
        rows += push_table(iterations=args.iterations, progress=True, hi=args.hi, cases={name: bases[name][0]},
                           **bases[name][1])
    print(format_table(rows, args.hi / 2 ** args.iterations), flush=True)
    if not args.no_profile:
        for r in rows:
            base, push = bases[r["case"]]
            print(f"{r['case']} {r['direction']}: recovery profile", file=sys.stderr, flush=True)
            r["profile"] = recovery_profile(base, r["direction"], r["on"], progress=True, workers=args.workers,
                                            **push)
        print("\n" + format_profile(rows), flush=True)
        if args.profile_plot is not None:
            from diagrams.plotting import plot_recovery_profile
            print(f"profile plot: {plot_recovery_profile(rows, args.profile_plot, target=RECOVERY_TARGET)}", flush=True)

    if args.sweep is not None:
        for r in rows:
            base, push = bases[r["case"]]
            print(f"{r['case']} {r['direction']}: sweep every {args.sweep:g} N s", file=sys.stderr, flush=True)
            r["sweep"] = recovery_sweep(base, r["direction"], sweep_impulses(r["on"], args.sweep), progress=True,
                                        workers=args.workers, **push)
        print("\n" + format_sweep(rows, args.sweep), flush=True)
        if args.sweep_plot is not None:
            from diagrams.plotting import plot_recovery_sweep
            print(f"sweep plot: {plot_recovery_sweep(rows, args.sweep_plot, target=RECOVERY_TARGET)}", flush=True)

    if args.plot is not None:
        off = next(r["off"] for r in rows if r["case"] == "CS" and r["direction"] == "forward")
        impulse = 0.8 * off
        print(f"plotting a forward CS push of {impulse:.1f} N s to {args.plot}", file=sys.stderr, flush=True)
        plot_zmp_error("standing", "forward", impulse, args.plot)
        print(f"plot: {args.plot} (forward CS push, {impulse:.1f} N s = 80 % of the stabilizer-off maximum)")


if __name__ == "__main__":
    main()
