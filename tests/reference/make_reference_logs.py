"""Writes the stored reference logs that ``tests/test_reference_logs.py`` compares against.

Run ``PYTHONPATH=. python tests/reference/make_reference_logs.py`` only when a change is
meant to change the physics, and say so in the commit: the test exists so that speed-ups
and refactors cannot change it unnoticed.
"""
from pathlib import Path

import numpy as np

#: (scenario, simulated seconds): a still stance and Experiment 1's foot moving in LS
RUNS = (("standing", 1.0), ("experiment1", 3.0))
#: logged signals kept, every EVERY-th sample
KEYS = ("com", "zmp", "p_waist", "rpy_waist", "p_l_sole", "p_r_sole", "fz_l", "fz_r", "q_cmd", "q_ref")
EVERY = 10
FOLDER = Path(__file__).resolve().parent


def run(name: str, duration: float) -> dict:
    from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
    from diagrams.scenario import load_scenario
    log = simulate(MakeHumanoidDiagram(load_scenario(name)), duration=duration).log
    return {key: np.asarray(log[key])[::EVERY] for key in ("t",) + KEYS}


def path(name: str) -> Path:
    return FOLDER / f"{name}.npz"


if __name__ == "__main__":
    for name, duration in RUNS:
        np.savez_compressed(path(name), **run(name, duration))
        print(f"wrote {path(name)}")
