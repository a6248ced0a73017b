"""Plots of a run's log: the panels people look at instead of reading numbers.

The ``*_figure`` functions return :class:`matplotlib.figure.Figure` objects made with
pyplot, so they display inline in a notebook; nothing here picks a backend at import.
:func:`plot_log` (the CLI's ``--plot``) saves them to PNG files and closes them.

The ``experiment*_criteria`` functions compute the numbers the paper reads off
Fig. 7 and Fig. 9 from a log, for the notebooks and for reports.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

SUPPORT_STATES = ("CS", "LBS", "LS", "RBS", "RS")
TWIST_TARGETS = ("head", "right_hand", "left_hand", "torso", "right_foot", "left_foot")
RIGHT_FOOT = TWIST_TARGETS.index("right_foot")
#: Columns of ``operator_twists`` for the right foot's vx and vz.
RIGHT_FOOT_VX = 6 * RIGHT_FOOT + 3
RIGHT_FOOT_VZ = 6 * RIGHT_FOOT + 5
#: The supervisor's foot-load threshold [N] (a sole carrying less is "unloaded").
FORCE_THRESHOLD = 50.0
#: The paper's Experiment 1 band: the ZMP stays within +-15 mm of its initial value.
ZMP_BAND = 0.015
#: The left sole's support polygon about the sole origin (paper, Experiment 2) [m].
LEFT_SOLE_X = (-0.11, 0.135)
LEFT_SOLE_Y = (-0.08, 0.06)


# ---------------------------------------------------------------- log helpers

def _codes(log: dict) -> np.ndarray:
    return np.array([SUPPORT_STATES.index(str(s)) for s in log["support_state"]], dtype=int)


def support_transitions(log: dict) -> list[tuple[float, str, str]]:
    """(time, from, to) of every support state change in the log."""
    states = np.asarray(log["support_state"]).astype(str)
    idx = np.nonzero(states[1:] != states[:-1])[0] + 1
    return [(float(log["t"][i]), states[i - 1], states[i]) for i in idx]


def reason_changes(log: dict) -> list[tuple[float, str]]:
    """(time, new reason) of every change of ``supervisor_reason`` ('' = none)."""
    if "supervisor_reason" not in log or len(log["t"]) == 0:
        return []
    reasons = np.asarray(log["supervisor_reason"]).astype(str)
    idx = np.nonzero(reasons[1:] != reasons[:-1])[0] + 1
    out = [(float(log["t"][i]), reasons[i]) for i in idx]
    if reasons[0]:
        out.insert(0, (float(log["t"][0]), reasons[0]))
    return out


def motion_start_index(log: dict) -> int:
    """Index of the first sample with a nonzero right-foot linear command (0 if none)."""
    tw = np.asarray(log["operator_twists"])[:, 6 * RIGHT_FOOT + 3:6 * RIGHT_FOOT + 6]
    moving = np.nonzero(np.any(np.abs(tw) > 1e-9, axis=1))[0]
    return int(moving[0]) if len(moving) else 0


def left_sole_bounds(log: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """World x_lo, x_hi, y_lo, y_hi (N each) of the left sole's polygon, about ``p_l_sole``."""
    p = np.asarray(log["p_l_sole"])
    return (p[:, 0] + LEFT_SOLE_X[0], p[:, 0] + LEFT_SOLE_X[1],
            p[:, 1] + LEFT_SOLE_Y[0], p[:, 1] + LEFT_SOLE_Y[1])


def experiment1_criteria(log: dict) -> dict:
    """Fig. 7's numbers: the right foot's x travel and the ZMP's largest deviation
    from its value at the start of the foot motion (the paper: within +-15 mm)."""
    i0 = motion_start_index(log)
    x_r = np.asarray(log["p_r_sole"])[i0:, 0]
    zmp = np.asarray(log["zmp"])[i0:]
    dev = zmp - zmp[0]
    max_dev = float(np.max(np.abs(dev))) if len(dev) else 0.0
    return {
        "motion_start": float(log["t"][i0]),
        "foot_x_travel": float(x_r.max() - x_r.min()) if len(x_r) else 0.0,
        "foot_x_range": (float(x_r.min() - x_r[0]), float(x_r.max() - x_r[0])) if len(x_r) else (0.0, 0.0),
        "zmp_dev_x_mm": 1e3 * float(np.max(np.abs(dev[:, 0]))) if len(dev) else 0.0,
        "zmp_dev_y_mm": 1e3 * float(np.max(np.abs(dev[:, 1]))) if len(dev) else 0.0,
        "zmp_max_dev_mm": 1e3 * max_dev,
        "zmp_within_band": bool(max_dev <= ZMP_BAND),
    }


def experiment2_criteria(log: dict) -> dict:
    """Fig. 9's numbers: when LBS -> LS happened (paper: about 16 s), how high the
    right foot rose, and whether the ZMP stayed inside the left sole's polygon
    from the transition until the support state changed again."""
    t = np.asarray(log["t"])
    z_r = np.asarray(log["p_r_sole"])[:, 2]
    t_ls = next((tt for tt, a, b in support_transitions(log) if a == "LBS" and b == "LS"), None)
    out = {"t_lbs_to_ls": t_ls, "max_lift": float(z_r.max() - z_r[0]) if len(z_r) else 0.0,
           "zmp_inside_left_sole": None, "zmp_margin_mm": None}
    if t_ls is None:
        return out
    i0 = int(np.searchsorted(t, t_ls))
    states = np.asarray(log["support_state"]).astype(str)
    later = np.nonzero(states[i0:] != "LS")[0]
    i1 = i0 + int(later[0]) if len(later) else len(t)
    zmp = np.asarray(log["zmp"])[i0:i1]
    x_lo, x_hi, y_lo, y_hi = (b[i0:i1] for b in left_sole_bounds(log))
    margin = np.min(np.stack([zmp[:, 0] - x_lo, x_hi - zmp[:, 0], zmp[:, 1] - y_lo, y_hi - zmp[:, 1]]))
    out.update(max_lift=float(z_r[i0:].max() - z_r[i0]),
               ls_interval=(float(t[i0]), float(t[i1 - 1])),
               zmp_inside_left_sole=bool(margin >= 0.0), zmp_margin_mm=1e3 * float(margin))
    return out


# ---------------------------------------------------------------- drawing helpers

def _finish(ax, ylabel: str, legend: bool = True) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend and ax.get_legend_handles_labels()[1]:
        ax.legend(loc="best", fontsize=7)


def _support_panel(ax, log: dict, *, mark_reasons: bool = True) -> None:
    t = log["t"]
    ax.step(t, _codes(log), where="post", label="support state")
    ax.set_yticks(range(len(SUPPORT_STATES)), SUPPORT_STATES)
    ax.set_ylim(-0.5, len(SUPPORT_STATES) - 0.5)
    for tt, a, b in support_transitions(log):
        ax.annotate(f"{a}->{b}", (tt, SUPPORT_STATES.index(b)), xytext=(3, 3),
                    textcoords="offset points", fontsize=7)
    if mark_reasons:
        for k, (tt, reason) in enumerate(reason_changes(log)):
            ax.axvline(tt, color="tab:red", ls=":", lw=0.8,
                       label="supervisor reason changes" if k == 0 else None)
            ax.annotate(reason or "(no reason)", (tt, len(SUPPORT_STATES) - 0.6), xytext=(2, 0),
                        textcoords="offset points", fontsize=6, rotation=270, va="top",
                        color="tab:red")
    _finish(ax, "support state")


def _force_panel(ax, log: dict) -> None:
    t = log["t"]
    ax.plot(t, log["fz_l"], label="left sole f_z")
    ax.plot(t, log["fz_r"], label="right sole f_z")
    ax.axhline(FORCE_THRESHOLD, color="k", ls="--", lw=0.8,
               label=f"{FORCE_THRESHOLD:.0f} N threshold")
    _finish(ax, "force [N]")


def _subplots(n: int, height: float):
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(n, 1, figsize=(9, height), sharex=True)
    return fig, np.atleast_1d(axes)


# ---------------------------------------------------------------- figures

def overview_figure(log: dict, title: str = ""):
    """Any scenario: operator commands, sole/waist x, ZMP/CoM x and y, foot forces, support state."""
    t = log["t"]
    fig, axes = _subplots(6, 14)
    ax = axes[0]
    tw = np.asarray(log["operator_twists"])
    for k, target in enumerate(TWIST_TARGETS):
        for j, axis in enumerate("xyz"):
            col = 6 * k + 3 + j
            if np.any(np.abs(tw[:, col]) > 1e-12):
                ax.plot(t, tw[:, col], label=f"{target} v{axis}")
    if not ax.get_lines():
        ax.text(0.5, 0.5, "no linear operator command", transform=ax.transAxes,
                ha="center", va="center", fontsize=8)
    _finish(ax, "command [m/s]")
    ax = axes[1]
    ax.plot(t, log["p_l_sole"][:, 0], label="left sole x")
    ax.plot(t, log["p_r_sole"][:, 0], label="right sole x")
    ax.plot(t, log["p_waist"][:, 0], label="waist x")
    _finish(ax, "x [m]")
    for ax, i, axis in ((axes[2], 0, "x"), (axes[3], 1, "y")):
        ax.plot(t, log["zmp"][:, i], label=f"ZMP {axis} (measured)")
        ax.plot(t, log["com"][:, i], label=f"CoM {axis} (measured)")
        ax.plot(t, log["com_ref"][:, i], "--", label=f"CoM {axis} (reference)")
        if "r_ref" in log:
            ax.plot(t, log["r_ref"][:, i], ":", label=f"r_ref {axis}")
        _finish(ax, f"{axis} [m]")
    _force_panel(axes[4], log)
    _support_panel(axes[5], log)
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def fig7_figure(log: dict):
    """The paper's Fig. 7 (Experiment 1): right foot x, waist x, ZMP x, ZMP y against
    time, each relative to its value at the start of the foot motion; the +-15 mm
    band about the ZMP's initial value is shaded."""
    t = log["t"]
    i0 = motion_start_index(log)
    fig, axes = _subplots(4, 10)
    series = (("right foot x", log["p_r_sole"][:, 0], "foot x [m]"),
              ("waist x", log["p_waist"][:, 0], "waist x [m]"),
              ("ZMP x", log["zmp"][:, 0], "ZMP x [m]"),
              ("ZMP y", log["zmp"][:, 1], "ZMP y [m]"))
    for ax, (name, y, ylabel) in zip(axes, series):
        ax.plot(t, y - y[i0], label=f"{name} (rel. to t = {t[i0]:.2f} s)")
        if name.startswith("ZMP"):
            ax.axhspan(-ZMP_BAND, ZMP_BAND, color="tab:green", alpha=0.15,
                       label=f"±{1e3 * ZMP_BAND:.0f} mm band")
            ax.set_ylim(-2.5 * ZMP_BAND, 2.5 * ZMP_BAND)
        ax.axvline(t[i0], color="0.5", ls=":", lw=0.8)
        _finish(ax, ylabel)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Fig. 7: foot position control with balance autonomy", fontsize=10)
    fig.tight_layout()
    return fig


def fig9_figure(log: dict):
    """The paper's Fig. 9 (Experiment 2): right foot z command, r_ref / CoM / ZMP in y
    and in x (left sole's polygon shaded), support state, foot forces."""
    t = log["t"]
    fig, axes = _subplots(5, 12)
    ax = axes[0]
    ax.plot(t, log["operator_twists"][:, RIGHT_FOOT_VZ], label="right foot vz command")
    ax.axhline(0.0, color="0.5", lw=0.5)
    _finish(ax, "vz [m/s]")
    x_lo, x_hi, y_lo, y_hi = left_sole_bounds(log)
    for ax, i, axis, lo, hi in ((axes[1], 1, "y", y_lo, y_hi), (axes[2], 0, "x", x_lo, x_hi)):
        ax.fill_between(t, lo, hi, color="tab:green", alpha=0.12, step="post",
                        label="left sole polygon")
        ax.plot(t, log["r_ref"][:, i], label=f"r_ref {axis}")
        ax.plot(t, log["com"][:, i], label=f"CoM {axis} (measured)")
        ax.plot(t, log["zmp"][:, i], label=f"ZMP {axis} (measured)", lw=0.8)
        _finish(ax, f"{axis} [m]")
    _support_panel(axes[3], log, mark_reasons=False)
    _force_panel(axes[4], log)
    for tt, a, b in support_transitions(log):
        for ax in axes:
            ax.axvline(tt, color="0.4", ls=":", lw=0.8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Fig. 9: stepping motion", fontsize=10)
    fig.tight_layout()
    return fig


SCENARIO_FIGURES = {"experiment1": ("fig7", fig7_figure), "experiment2": ("fig9", fig9_figure)}


def plot_log(log: dict, path: str, *, title: str = "", scenario_name: str = "") -> list[str]:
    """Saves the overview to ``path``; for ``experiment1`` / ``experiment2`` also the
    Fig. 7 / Fig. 9 figure as ``<stem>_fig7.png`` / ``<stem>_fig9.png`` next to it.
    Returns the paths written."""
    import matplotlib
    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")   # the CLI: no display; a notebook keeps its own backend
    import matplotlib.pyplot as plt

    written = []
    figures = [(str(path), overview_figure(log, title=title))]
    name = Path(scenario_name).stem if scenario_name else ""
    if name in SCENARIO_FIGURES:
        suffix, make = SCENARIO_FIGURES[name]
        p = Path(path)
        figures.append((str(p.with_name(f"{p.stem}_{suffix}{p.suffix}")), make(log)))
    for out, fig in figures:
        try:
            fig.savefig(out, dpi=110)
            written.append(out)
        finally:
            plt.close(fig)
    return written


# ---------------------------------------------------------------- the capture step

def capture_step_figure(log: dict, title: str = ""):
    """A run with a capture step: the plan view (soles before and after, the swing sole's
    path, the CoM, its capture point and the measured ZMP from the push on) and, over
    time, the ZMP error against the stabilizer's reference with the reflex's phases and
    the foot forces. Raises ValueError if the run has no capture step."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from systems.stepping.capture_step import GRAVITY, LANDED, PHASE_NAMES, SWING, CaptureStepState
    from systems.zmp import sole_polygon_in_world

    step = log.get("capture_step_state")
    if step is None or not np.any(step[:, CaptureStepState.column("phase")] == SWING):
        raise ValueError("capture_step_figure: the log has no capture step (capture_step_state never swings)")
    t = np.asarray(log["t"], float)
    phase = step[:, CaptureStepState.column("phase")]
    first = int(np.flatnonzero(phase == SWING)[0])
    start = max(first - int(0.2 / max(t[1] - t[0], 1e-9)), 0)
    swing_side = CaptureStepState.from_vector(step[first]).swing_side
    com = np.asarray(log["com"], float)
    omega = np.sqrt(GRAVITY / com[:, 2])
    v = np.gradient(com[:, :2], t, axis=0)
    xi = com[:, :2] + v / omega[:, None]

    fig = plt.figure(figsize=(12, 6))
    plan = fig.add_subplot(1, 2, 1)
    for k, (when, style) in enumerate(((start, dict(fill=False, ls="--", ec="0.5")),
                                       (len(t) - 1, dict(fill=True, fc="tab:green", alpha=0.25, ec="tab:green")))):
        for side in ("left", "right"):
            key = f"p_{side[0]}_sole"
            corners = sole_polygon_in_world(side, log[key][when], log[f"rpy_{side[0]}_sole"][when][2])
            plan.add_patch(Polygon(corners, closed=True, **style,
                                   label=(("soles before the push" if k == 0 else "soles at the end")
                                          if side == "left" else None)))
    key = f"p_{swing_side[0]}_sole"
    plan.plot(log[key][start:, 0], log[key][start:, 1], color="tab:purple", lw=1.5,
              label=f"{swing_side} sole origin (swing foot)")
    plan.plot(com[start:, 0], com[start:, 1], color="k", lw=1.2, label="CoM")
    plan.plot(xi[start:, 0], xi[start:, 1], color="tab:red", lw=0.8, ls=":", label="capture point")
    zmp = np.asarray(log["zmp"], float)[start:]
    plan.plot(zmp[:, 0], zmp[:, 1], ".", ms=2, color="tab:blue", alpha=0.5, label="measured ZMP")
    landed = np.flatnonzero(phase == LANDED)
    if len(landed):
        p_land = CaptureStepState.from_vector(step[landed[0]]).p_land[:2]
        plan.plot(*p_land, "x", color="tab:purple", ms=9, mew=2, label="landing point (sole origin)")
    plan.set_aspect("equal")
    plan.set_xlabel("x [m]")
    plan.set_ylabel("y [m]")
    plan.grid(True, alpha=0.3)
    plan.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=7)
    plan.set_title("plan view", fontsize=10)

    speed = "v_joints" in log
    rows = 3 if speed else 2
    err_ax = fig.add_subplot(rows, 2, 2)
    ref = np.asarray(log.get("stabilizer_zmp_ref", log["com_ref"]), float)[:, :2]
    err = np.linalg.norm(np.asarray(log["zmp"], float) - ref, axis=1)
    err_ax.plot(t, 1e3 * err, color="tab:blue", lw=1, label="|ZMP - reference|")
    err_ax.axhline(10.0, color="k", ls="--", lw=0.8, label="10 mm")
    colours = {SWING: "tab:orange", LANDED: "tab:green", 3: "tab:red"}
    for code, colour in colours.items():
        on = phase == code
        if np.any(on):
            err_ax.fill_between(t, 0, 1, where=on, color=colour, alpha=0.15,
                                transform=err_ax.get_xaxis_transform(), label=PHASE_NAMES[code])
    err_ax.set_ylim(0, min(400.0, 1.1e3 * np.nanmax(err[start:])))
    _finish(err_ax, "ZMP error [mm]")
    force_ax = fig.add_subplot(rows, 2, 4, sharex=err_ax)
    _force_panel(force_ax, log)
    if speed:
        speed_ax = fig.add_subplot(rows, 2, 6, sharex=err_ax)
        _joint_speed_panel(speed_ax, log)
        speed_ax.set_xlabel("t [s]")
    else:
        force_ax.set_xlabel("t [s]")
    err_ax.set_xlim(t[start], t[-1])
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _joint_speed_panel(ax, log: dict) -> None:
    """The fastest joint's measured speed and commanded rate (rad/s) against the model's
    declared velocity limit (the stabilizer's law 6), the model the log names (``robot``;
    the project's model for a log without it)."""
    from models.robot_description import HUMANOID, robot_description
    from systems.humanoid_model import joint_velocity_limits, make_reference_plant
    robot = robot_description(str(log["robot"])) if "robot" in log else HUMANOID
    limit = float(np.max(joint_velocity_limits(make_reference_plant(robot))))
    t = np.asarray(log["t"], float)
    ax.plot(t, np.abs(np.asarray(log["v_joints"], float)).max(axis=1), color="tab:blue", lw=1,
            label="fastest joint, measured")
    if "q_cmd" in log and len(t) > 1:
        rate = np.abs(np.diff(np.asarray(log["q_cmd"], float), axis=0)).max(axis=1) / np.diff(t)
        ax.plot(t[1:], rate, color="tab:orange", lw=0.8, alpha=0.8, label="fastest joint, commanded")
    ax.axhline(limit, color="k", ls="--", lw=0.8, label=f"declared limit {limit:g} rad/s")
    _finish(ax, "joint speed [rad/s]")


def _save_figure(make, path) -> str:
    """Saves the figure ``make()`` returns to ``path`` (PNG, closed afterwards; the Agg
    backend unless pyplot is already in use, e.g. in a notebook); returns the path."""
    import matplotlib
    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = make()
    try:
        fig.savefig(str(path), dpi=110)
    finally:
        plt.close(fig)
    return str(path)


def plot_capture_step(log: dict, path: str, *, title: str = "") -> str:
    """Saves :func:`capture_step_figure` to ``path``; returns it."""
    return _save_figure(lambda: capture_step_figure(log, title=title), path)


def _recovery_lines(ax, rows: list[dict], key: str, x_of, ceiling: float, label) -> None:
    """One line per row of its pushes ``r[key]`` at ``x_of(r, impulse)``: filled markers
    where a capture step was taken, open where not, a triangle at ``ceiling`` for a push
    survived but not back, a cross there for a fall."""
    for r in rows:
        x = np.array([x_of(r, p["impulse"]) for p in r[key]])
        rec = np.array([p["recovery"] for p in r[key]], float)
        fell = np.array([p["fell"] for p in r[key]])
        stepped = np.array([p["stepped"] for p in r[key]])
        shown = np.where(np.isfinite(rec), np.minimum(rec, ceiling), ceiling)
        line, = ax.plot(x[~fell], shown[~fell], "-", label=label(r))
        color = line.get_color()
        ok = ~fell & np.isfinite(rec)
        ax.plot(x[ok & stepped], shown[ok & stepped], "o", color=color)
        ax.plot(x[ok & ~stepped], shown[ok & ~stepped], "o", color=color, markerfacecolor="white")
        ax.plot(x[~fell & ~np.isfinite(rec)], shown[~fell & ~np.isfinite(rec)], "^", color=color)
        ax.plot(x[fell], np.full(int(fell.sum()), ceiling), "x", color=color)


def _recovery_axes(ax, target: float, ceiling: float, xlabel: str, title: str) -> None:
    ax.axhline(target, color="k", ls="--", lw=1, label=f"target {target} s")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("ZMP back within 10 mm after [s]")
    ax.set_ylim(0.0, ceiling + 0.1)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")


RECOVERY_CEILING = 3.2  # s: the top of a recovery plot's axis, where falls and pushes not back are drawn


def recovery_profile_figure(rows: list[dict], target: float = 1.5, title: str = ""):
    """The ZMP recovery (s after the push) against the push (% of each case's stabilized
    maximum), one line per row of the push benchmark (``case``, ``direction`` and a
    ``profile`` from :func:`diagrams.push_recovery.recovery_profile`, whose impulses are
    fractions of ``on``): filled markers where a capture step was taken, crosses for a
    fall, a triangle at the top for a push survived but not back, the target dashed."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.5, 4.8))
    _recovery_lines(ax, rows, "profile", lambda r, i: 100.0 * i / r["on"], RECOVERY_CEILING,
                    lambda r: f"{r['case']} {r['direction']} (max {r['on']:.0f} N s)")
    _recovery_axes(ax, target, RECOVERY_CEILING, "push [% of the stabilized maximum]",
                   title or "recovery after a survived push (filled: a capture step; ▲ not back; × fell)")
    fig.tight_layout()
    return fig


def recovery_sweep_figure(rows: list[dict], target: float = 1.5, ratio: float = 1.5, title: str = ""):
    """The ZMP recovery (s after the push) against the push in multiples of the largest
    impulse the robot survives without the stabilizer (``off``), one line per row with a
    ``sweep`` from :func:`diagrams.push_recovery.recovery_sweep`; markers as in
    :func:`recovery_profile_figure`, the recovery target dashed and ``ratio`` x off dotted."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.5, 4.8))
    _recovery_lines(ax, rows, "sweep", lambda r, i: i / r["off"], RECOVERY_CEILING,
                    lambda r: f"{r['case']} {r['direction']} (off {r['off']:.0f}, on {r['on']:.0f} N s)")
    ax.axvline(ratio, color="k", ls=":", lw=1, label=f"{ratio} x off")
    _recovery_axes(ax, target, RECOVERY_CEILING, "push [multiples of the stabilizer-off maximum]",
                   title or "recovery on a grid of pushes (filled: a capture step; ▲ not back; × fell)")
    fig.tight_layout()
    return fig


def plot_recovery_profile(rows: list[dict], path: str, *, target: float = 1.5) -> str:
    """Saves :func:`recovery_profile_figure` to ``path``; returns it."""
    return _save_figure(lambda: recovery_profile_figure(rows, target=target), path)


def plot_recovery_sweep(rows: list[dict], path: str, *, target: float = 1.5) -> str:
    """Saves :func:`recovery_sweep_figure` to ``path``; returns it."""
    return _save_figure(lambda: recovery_sweep_figure(rows, target=target), path)
