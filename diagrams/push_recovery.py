"""Push recovery: how hard a push on the waist the humanoid survives, with and without
the stabilizer, and how fast its ZMP comes back to the reference afterwards.

A push is a constant force on the ``waist`` origin for ``push_duration`` s (0.1 s by
default), along +x (``forward``), +y (``lateral``) or -y (``lateral_right``) in world axes; its impulse (N s)
is ``force * push_duration``. The robot stands still (the operator timeline is cleared)
in the base scenario's stance: ``standing`` is double support (CS), ``experiment1`` is
single support on the left foot (LS, right foot 3 cm up).

* :func:`push_scenario` builds the scenario of one push;
* :func:`survives` runs it and says whether the robot stayed up (the scenario's fall
  criteria, checked every 0.1 s until ``settle`` s after the push);
* :func:`max_survived_impulse` bisects over the impulse; its resolution is
  ``hi / 2**iterations`` (80 / 2**7 = 0.625 N s by default), and the value returned is
  the largest impulse *found* survived (a lower bound of the true maximum, within that
  resolution, under the assumption that survival is monotonic in the impulse);
* :func:`zmp_recovery_time` is the time after the push's end until the measured ZMP stays
  within ``tol`` of the *static* ZMP reference, the horizontal projection of the RMC's
  CoM reference ``com_ref[:, :2]``, for the rest of the run;
* :func:`push_table` gathers the four cases CS/LS x forward/lateral;
* :func:`recovery_profile` and :func:`recovery_sweep` push the stabilized robot at
  fractions of its maximum or on a grid of impulses (:func:`sweep_impulses`), and
  :func:`summarize_profile` says up to which impulse every survived push came back;
* :func:`lip_push_bound` and :func:`ankle_strategy_bound` give the largest impulse that
  *any* controller keeping both feet where they are and the centroidal angular momentum
  at zero can survive (the linear inverted pendulum with its ZMP pinned at the polygon's
  edge); the table reports it beside the measured maxima;
* :func:`plot_zmp_error` plots the ZMP error norm for one push, with and without the
  stabilizer.
"""

from __future__ import annotations

import copy
import math
import sys
from pathlib import Path

import numpy as np

from diagrams.humanoid_diagram import MakeHumanoidDiagram, SimulationResult, simulate
from diagrams.scenario import Disturbance, Scenario, load_scenario
from models.robot_description import robot_description
from systems.motion.rmc import GRAVITY
from systems.zmp import convex_hull, distance_to_edge_along, sole_polygon_in_world

#: N: both soles below this force is a flight (no foot on the ground).
FLIGHT_FORCE = 5.0
#: A sole the stance lifts by more than this is not a support (m).
SUPPORT_HEIGHT = 0.005

#: Unit push directions (world axes): ``lateral`` is +y (toward the left foot, the support
#: foot in LS), ``lateral_right`` is -y (toward the right foot, the free foot in LS).
DIRECTIONS = {"forward": (1.0, 0.0, 0.0), "lateral": (0.0, 1.0, 0.0), "lateral_right": (0.0, -1.0, 0.0)}
#: The directions of the table: the issue's forward and lateral, and in LS also the
#: lateral push toward the free foot, the one a capture step can catch (in CS it is the
#: mirror image of ``lateral``).
TABLE_DIRECTIONS = ("forward", "lateral")
CASE_DIRECTIONS = {"LS": ("forward", "lateral", "lateral_right")}
#: The support cases of the table and the shipped scenario each starts from.
CASES = {"CS": "standing", "LS": "experiment1"}
#: The issue's targets.
RATIO_TARGET = 1.5
ZMP_TOLERANCE = 0.010      # m
RECOVERY_TARGET = 1.5      # s after the push's end
RECOVERY_FRACTION = 0.8    # recovery measured at this fraction of the stabilized maximum


def _base_scenario(base: str | Scenario) -> Scenario:
    return copy.deepcopy(base) if isinstance(base, Scenario) else load_scenario(base)


def push_scenario(base: str | Scenario, direction: str, impulse: float, *, stabilizer: bool,
                  push_start: float = 1.5, push_duration: float = 0.1,
                  settle: float = 3.0) -> Scenario:
    """The scenario of one push of ``impulse`` N s along ``direction`` on the scenario robot's
    floating base (the project model's ``waist``).

    ``base`` is a scenario (copied, not modified) or the name of a shipped one. Its
    disturbances are replaced by the single push, its operator timeline is cleared, the
    stabilizer is switched on or off (``stabilizer``; its subsystems keep the base's
    settings), and the run lasts until ``settle`` s after the push's end.
    """
    if direction not in DIRECTIONS:
        raise ValueError(f"direction {direction!r}: one of {', '.join(DIRECTIONS)}")
    if push_duration <= 0 or push_start < 0 or settle < 0:
        raise ValueError("push_duration > 0, push_start >= 0 and settle >= 0 are required")
    s = _base_scenario(base)
    force = impulse / push_duration
    # on the scenario robot's floating base (the project model's ``waist``, JVRC-1's ``PELVIS_S``)
    s.disturbances = [Disturbance(start=push_start, end=push_start + push_duration,
                                  body=robot_description(s.robot).base_body,
                                  force=[force * c for c in DIRECTIONS[direction]])]
    s.operator = []
    s.stabilizer.enabled = bool(stabilizer)
    s.duration = push_start + push_duration + settle
    s.description = (f"{impulse:.3g} N s {direction} waist push at t = {push_start} s "
                     f"for {push_duration} s, stabilizer {'on' if stabilizer else 'off'}")
    return s


def survives(base: str | Scenario, direction: str, impulse: float, *, stabilizer: bool,
             **push) -> tuple[bool, SimulationResult]:
    """Runs one push (:func:`push_scenario` with ``push`` keywords); (not fallen, result)."""
    scenario = push_scenario(base, direction, impulse, stabilizer=stabilizer, **push)
    result = simulate(MakeHumanoidDiagram(scenario))
    return (not result.fell), result


def max_survived_impulse(base: str | Scenario, direction: str, *, stabilizer: bool,
                         hi: float = 80.0, iterations: int = 7, progress: bool = False,
                         **push) -> float:
    """The largest impulse (N s) survived, by bisection over [0, ``hi``].

    Each of the ``iterations`` steps runs one push at the middle of the bracket and keeps
    the half where survival changes; the result is the bracket's lower end, the largest
    impulse found survived (0.0 if none), within ``hi / 2**iterations`` N s below the
    true threshold (assuming survival is monotonic in the impulse). ``hi`` itself is never
    run: a result of ``hi - hi / 2**iterations`` means the threshold may lie beyond ``hi``.
    """
    lo, up = 0.0, float(hi)
    for i in range(iterations):
        mid = 0.5 * (lo + up)
        ok, result = survives(base, direction, mid, stabilizer=stabilizer, **push)
        if ok:
            lo = mid
        else:
            up = mid
        if progress:
            why = "survived" if ok else f"fell ({result.fall_reason})"
            print(f"    step {i + 1}/{iterations}: {mid:7.3f} N s {why}", file=sys.stderr, flush=True)
    return lo


def lip_push_bound(mass: float, com_height: float, distance: float, push_duration: float,
                   gravity: float = GRAVITY) -> float:
    """The largest impulse (N s) of a constant push lasting ``push_duration`` s that a
    linear inverted pendulum of ``mass`` kg at ``com_height`` m can survive with its ZMP
    anywhere in its support polygon, when the CoM starts at rest ``distance`` m from the
    polygon's edge in the push's direction.

    With omega = sqrt(g / z), the capture point xi = x + xdot / omega obeys
    xidot = omega (xi - p) + F / (m omega). The best any ankle strategy can do is to put
    the ZMP p on the edge from the first instant; the robot is then still capturable at
    the push's end T if xi(T) <= edge, that is

        F T <= m omega^2 d T e^(omega T) / (e^(omega T) - 1)

    which tends to m omega d (an instantaneous velocity change of omega d) as T -> 0.
    Beating it needs a step, or centroidal angular momentum (a hip or flywheel strategy).
    """
    if mass <= 0 or com_height <= 0 or distance < 0 or push_duration < 0:
        raise ValueError("mass > 0, com_height > 0, distance >= 0 and push_duration >= 0 are required")
    omega = math.sqrt(gravity / com_height)
    wt = omega * push_duration
    factor = 1.0 if wt < 1e-9 else wt * math.exp(wt) / math.expm1(wt)
    return mass * omega * distance * factor


def ankle_strategy_bound(base: str | Scenario, direction: str, *, push_duration: float = 0.1) -> float:
    """:func:`lip_push_bound` for the scenario's initial stance: the plant's mass, its
    initial CoM height and ground projection, and the distance from that projection to
    the edge of the support polygon (the hull of the soles the stance does not lift) along
    ``direction`` (N s). On a slope it is the flat-ground bound of the same stance."""
    if direction not in DIRECTIONS:
        raise ValueError(f"direction {direction!r}: one of {', '.join(DIRECTIONS)}")
    scenario = _base_scenario(base)
    lift = {"left": scenario.stance.left_foot_lift, "right": scenario.stance.right_foot_lift}
    station = MakeHumanoidDiagram(scenario)
    plant = station.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, station.q0)
    p_WCom = plant.CalcCenterOfMassPositionInWorld(context)
    corners = []
    for side, frame in station.robot.sole_frames.items():
        X_WS = plant.GetFrameByName(frame).CalcPoseInWorld(context)
        if lift[side] <= SUPPORT_HEIGHT:
            yaw = math.atan2(X_WS.rotation().matrix()[1, 0], X_WS.rotation().matrix()[0, 0])
            corners.append(sole_polygon_in_world(side, X_WS.translation(), yaw, station.robot))
    if not corners:
        raise ValueError("no sole starts on the ground: there is no support polygon")
    hull = convex_hull(np.vstack(corners))
    distance = distance_to_edge_along(p_WCom[:2], np.asarray(DIRECTIONS[direction][:2]), hull)
    mass = plant.CalcTotalMass(context)
    return lip_push_bound(mass, float(p_WCom[2]), distance, push_duration)


def zmp_reference(log: dict) -> np.ndarray:
    """(N x 2, m, W) the static ZMP reference: the stabilizer's (``stabilizer_zmp_ref``,
    which after a capture step's touchdown is mapped onto the new stance) when it ran,
    else the CoM reference's ground projection ``com_ref[:, :2]``."""
    if "stabilizer_zmp_ref" in log:
        return np.asarray(log["stabilizer_zmp_ref"], float)[:, :2]
    return np.asarray(log["com_ref"], float)[:, :2]


def zmp_error(log: dict) -> tuple[np.ndarray, np.ndarray]:
    """(t, |ZMP - static reference| in m), the reference of :func:`zmp_reference`; NaN where unloaded."""
    t = np.asarray(log["t"], float)
    err = np.linalg.norm(np.asarray(log["zmp"], float)[:, :2] - zmp_reference(log), axis=1)
    return t, err


def zmp_recovery_time(result: SimulationResult, push_end: float, tol: float = ZMP_TOLERANCE) -> float:
    """Seconds after ``push_end`` until |ZMP - reference| < ``tol`` for the rest of the run.

    The reference is the static ZMP reference of :func:`zmp_reference` (not the RMC's
    dynamic ``zmp_ref``). A sample without a ZMP (no
    foot loaded: NaN) counts as outside. ``inf`` if the robot fell, if the run ends
    outside the band or has no sample after ``push_end``; 0.0 if the ZMP never leaves it.
    """
    if result.fell:
        return math.inf
    t, err = zmp_error(result.log)
    after = t >= push_end - 1e-9
    if not np.any(after):
        return math.inf
    t, err = t[after], err[after]
    outside = ~(err < tol)          # NaN is outside
    if not np.any(outside):
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    if last == len(t) - 1:
        return math.inf
    return float(t[last + 1] - push_end)


def sloped(base: str | Scenario, roll_deg: float) -> Scenario:
    """``base`` on ground rolled by ``roll_deg`` (a lateral slope; the soles start level
    and the stabilizer's foot adjustment lays them on it)."""
    s = _base_scenario(base)
    s.ground_tilt_deg = [float(roll_deg), 0.0]
    s.description = f"{s.description.strip()} On a {roll_deg:g} deg lateral slope."
    return s


def push_table(iterations: int = 7, progress: bool = True, *, hi: float = 80.0, cases: dict | None = None,
               **push) -> list[dict]:
    """Rows for the ``cases`` (name -> base scenario or its name; default ``CASES``, CS and
    LS) x their directions (``CASE_DIRECTIONS``, else ``TABLE_DIRECTIONS``).

    Each row: ``case``, ``direction``, ``off``/``on`` (largest impulse survived without /
    with the stabilizer, N s, resolution ``hi / 2**iterations``), ``paper`` (the same
    with the paper's method alone, ``method: paper``: its three reflexes and force
    distribution, no capture step), ``bound`` (the
    :func:`ankle_strategy_bound`, N s), ``ratio`` (on / off),
    ``met`` (ratio >= 1.5), ``recovery_impulse`` (80 % of ``on``), ``recovery`` (the
    :func:`zmp_recovery_time` of that push with the stabilizer, s; inf if it fell or
    never came back), ``recovery_met`` (recovery <= 1.5 s).
    """
    push_start = push.get("push_start", 1.5)
    push_duration = push.get("push_duration", 0.1)
    rows = []
    for case, base in (CASES if cases is None else cases).items():
        for direction in CASE_DIRECTIONS.get(case, TABLE_DIRECTIONS):
            row = {"case": case, "direction": direction}
            paper = _base_scenario(base)
            paper.method = "paper"
            for key, on, scenario in (("off", False, base), ("paper", True, paper), ("on", True, base)):
                if progress:
                    print(f"{case} {direction}, stabilizer {key}:", file=sys.stderr, flush=True)
                row[key] = max_survived_impulse(scenario, direction, stabilizer=on, hi=hi,
                                                iterations=iterations, progress=progress, **push)
            row["bound"] = ankle_strategy_bound(base, direction, push_duration=push_duration)
            row["ratio"] = row["on"] / row["off"] if row["off"] > 0 else math.inf
            row["met"] = row["ratio"] >= RATIO_TARGET
            impulse = RECOVERY_FRACTION * row["on"]
            _, result = survives(base, direction, impulse, stabilizer=True, **push)
            row["recovery_impulse"] = impulse
            row["recovery"] = zmp_recovery_time(result, push_start + push_duration)
            row["recovery_met"] = row["recovery"] <= RECOVERY_TARGET
            if progress:
                print(f"  recovery at {impulse:.2f} N s: {row['recovery']:.3f} s"
                      + (f" (fell: {result.fall_reason})" if result.fell else ""), file=sys.stderr, flush=True)
            rows.append(row)
    return rows


#: The fractions of the stabilized maximum at which :func:`recovery_profile` pushes.
PROFILE_FRACTIONS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


def flight_time(log: dict, *, force: float = FLIGHT_FORCE, after: float = 0.5) -> float:
    """Seconds of the log after ``after`` s during which neither sole carries ``force`` N
    (no foot on the ground; the samples are 5 ms apart)."""
    t = np.asarray(log["t"], float)
    unloaded = (np.asarray(log["fz_l"]) < force) & (np.asarray(log["fz_r"]) < force) & (t > after)
    return float(np.count_nonzero(unloaded)) * (float(t[1] - t[0]) if len(t) > 1 else 0.0)


def _push_point(args) -> dict:
    base, direction, impulse, push = args
    ok, result = survives(base, direction, impulse, stabilizer=True, **push)
    step_state = result.log.get("capture_step_state")
    stepped = step_state is not None and bool(np.any(np.asarray(step_state)[:, 0] != 0))
    push_end = push.get("push_start", 1.5) + push.get("push_duration", 0.1)
    return {"impulse": impulse, "fell": not ok, "stepped": stepped,
            "recovery": zmp_recovery_time(result, push_end), "flight": flight_time(result.log)}


def recovery_sweep(base: str | Scenario, direction: str, impulses, *, progress: bool = False,
                   workers: int = 1, **push) -> list[dict]:
    """The stabilized robot pushed at each of ``impulses`` (N s), in that order. One dict
    per push: ``impulse`` (N s), ``fell``, ``stepped`` (a capture step was taken),
    ``recovery`` (s, :func:`zmp_recovery_time`; inf if it fell or never came back),
    ``flight`` (s with no foot on the ground, :func:`flight_time`).
    ``workers`` > 1 runs the pushes in that many processes (each push is independent)."""
    jobs = [(base, direction, float(i), push) for i in impulses]
    if workers > 1 and len(jobs) > 1:
        from concurrent.futures import ProcessPoolExecutor
        with ProcessPoolExecutor(min(workers, len(jobs))) as pool:
            return _collect(pool.map(_push_point, jobs), direction, progress)
    return _collect(map(_push_point, jobs), direction, progress)


def _collect(points, direction: str, progress: bool) -> list[dict]:
    """The pushes' dicts in order, each reported to stderr as it comes if ``progress``."""
    rows = []
    for r in points:
        rows.append(r)
        if progress:
            _report_point(direction, r)
    return rows


def _report_point(direction: str, r: dict) -> None:
    print(f"  {direction} {r['impulse']:.1f} N s: " + ("fell" if r["fell"] else f"{r['recovery']:.2f} s")
          + (" (stepped)" if r["stepped"] else ""), file=sys.stderr, flush=True)


def sweep_impulses(on_max: float, step: float, lowest_fraction: float = PROFILE_FRACTIONS[0]) -> list[float]:
    """The grid of a sweep: every multiple of ``step`` (N s) from ``lowest_fraction`` of
    ``on_max`` up to ``on_max``, and ``on_max`` itself."""
    if step <= 0:
        raise ValueError(f"step {step!r}: a sweep's step must be > 0 N s")
    first = math.ceil(lowest_fraction * on_max / step - 1e-9)
    grid = [round(k * step, 6) for k in range(first, int(math.floor(on_max / step + 1e-9)) + 1)]
    return grid if grid and abs(grid[-1] - on_max) < 1e-6 else grid + [on_max]


def recovery_profile(base: str | Scenario, direction: str, on_max: float, *,
                     fractions=PROFILE_FRACTIONS, progress: bool = False, workers: int = 1, **push) -> list[dict]:
    """The issue's recovery target taken literally, "after a push that it survives": the
    stabilized robot pushed at each of ``fractions`` of ``on_max`` (N s, its largest
    survived impulse); :func:`recovery_sweep` at those impulses."""
    return recovery_sweep(base, direction, [f * on_max for f in fractions], progress=progress,
                          workers=workers, **push)


def summarize_profile(profile: list[dict], target: float = RECOVERY_TARGET) -> dict:
    """Of the survived pushes of a :func:`recovery_profile`: ``survived`` (how many),
    ``met`` (how many recovered within ``target`` s), ``worst`` (the longest recovery, s)
    and ``met_up_to`` (the largest impulse, N s, up to which every survived push met it;
    0 if the first did not), ``grounded_up_to`` (the largest impulse up to which no push,
    survived or not, left both feet off the ground; 0 if the first did) and ``flights``
    (how many pushes did)."""
    survived = [r for r in profile if not r["fell"]]
    met_up_to = 0.0
    for r in sorted(survived, key=lambda r: r["impulse"]):
        if r["recovery"] > target:
            break
        met_up_to = r["impulse"]
    grounded_up_to = 0.0
    for r in sorted(profile, key=lambda r: r["impulse"]):
        if r.get("flight", 0.0) > 0.0:
            break
        grounded_up_to = r["impulse"]
    return {"survived": len(survived), "met": sum(r["recovery"] <= target for r in survived),
            "worst": max((r["recovery"] for r in survived), default=math.nan), "met_up_to": met_up_to,
            "grounded_up_to": grounded_up_to, "flights": sum(r.get("flight", 0.0) > 0.0 for r in profile)}


def plot_zmp_error(base: str | Scenario, direction: str, impulse: float, path: str | Path, *,
                   tol: float = ZMP_TOLERANCE, **push):
    """Plots |ZMP - static reference| (mm) vs time for the same push without and with the
    stabilizer, the 0-``tol`` band and the push interval shaded; saves it to ``path``.

    Returns ``{"off": result, "on": result}``.
    """
    import matplotlib
    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    push_start = push.get("push_start", 1.5)
    push_duration = push.get("push_duration", 0.1)
    results = {}
    fig, ax = plt.subplots(figsize=(8, 5))
    ax.axhspan(0.0, tol * 1e3, color="tab:green", alpha=0.15, label=f"within {tol * 1e3:.0f} mm")
    ax.axvspan(push_start, push_start + push_duration, color="tab:red", alpha=0.2,
               label=f"push {impulse:.1f} N s {direction}")
    ax.axvline(push_start + push_duration + RECOVERY_TARGET, color="0.4", ls=":", lw=1,
               label=f"push end + {RECOVERY_TARGET} s")
    for key, on, color in (("off", False, "tab:orange"), ("on", True, "tab:blue")):
        _, result = survives(base, direction, impulse, stabilizer=on, **push)
        results[key] = result
        t, err = zmp_error(result.log)
        rec = zmp_recovery_time(result, push_start + push_duration, tol)
        label = f"stabilizer {key}: " + (f"fell ({result.fall_reason})" if result.fell else
                                         f"recovered in {rec:.2f} s" if math.isfinite(rec) else
                                         "not back within the band")
        ax.plot(t, err * 1e3, color=color, lw=1.2, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|ZMP - reference| (mm)")
    ax.set_title(f"ZMP error after a {direction} waist push of {impulse:.1f} N s in {push_duration} s\n"
                 "(reference: the stabilizer's static ZMP reference)", fontsize=10)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return results
