"""Renders docs/capture_step.png: a 50 N s forward push on the waist in single support
(1.5 times what the robot survives without the stabilizer), caught by a capture step.

    python docs/make_capture_step_figure.py
"""
from pathlib import Path

from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.plotting import plot_capture_step
from diagrams.push_recovery import push_scenario


def main():
    scenario = push_scenario("experiment1", "forward", 50.0, stabilizer=True, settle=3.5)
    result = simulate(MakeHumanoidDiagram(scenario))
    out = Path(__file__).parent / "capture_step.png"
    plot_capture_step(result.log, out, title=scenario.description + (" - fell" if result.fell else ""))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
