"""Plots of a run's log: the panels people look at instead of reading numbers."""
from __future__ import annotations

import numpy as np

SUPPORT_STATES = ("CS", "LBS", "LS", "RBS", "RS")


def plot_log(log: dict, path: str, *, title: str = "") -> None:
    """ZMP and CoM (x, y), foot normal forces and support state against time, saved to ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = log["t"]
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    for ax, i, axis in ((axes[0], 0, "x"), (axes[1], 1, "y")):
        ax.plot(t, log["zmp"][:, i], label=f"ZMP {axis} (measured)")
        ax.plot(t, log["com"][:, i], label=f"CoM {axis} (measured)")
        ax.plot(t, log["com_ref"][:, i], "--", label=f"CoM {axis} (reference)")
        if "r_ref" in log:
            ax.plot(t, log["r_ref"][:, i], ":", label=f"r_ref {axis}")
        ax.set_ylabel(f"{axis} [m]")
        ax.legend(loc="best", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[2].plot(t, log["fz_l"], label="left sole f_z")
    axes[2].plot(t, log["fz_r"], label="right sole f_z")
    axes[2].set_ylabel("force [N]")
    axes[2].legend(loc="best", fontsize=8)
    axes[2].grid(True, alpha=0.3)
    codes = np.array([SUPPORT_STATES.index(s) for s in log["support_state"]])
    axes[3].step(t, codes, where="post")
    axes[3].set_yticks(range(len(SUPPORT_STATES)), SUPPORT_STATES)
    axes[3].set_ylabel("support state")
    axes[3].set_xlabel("time [s]")
    axes[3].grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
