"""Renders the capture step figures:

- docs/capture_step.png: a 50 N s forward push on the waist in single support (1.5
  times what the robot survives without the stabilizer), caught by a capture step;
- docs/crossover_step.png: a 20 N s lateral push toward the support foot in single
  support (the unstabilized robot survives 17.8 N s), caught by the free foot crossing
  in front of it;
- docs/follow_up_step.png: a 26 N s lateral push toward the support foot in single
  support (1.46 times the unstabilized limit), beyond the crossing leg's reach: the
  crossover, then the lifted support foot stepping out beyond the crossed foot.

    python docs/make_capture_step_figure.py
"""
from pathlib import Path

from diagrams.humanoid_diagram import MakeHumanoidDiagram, simulate
from diagrams.plotting import plot_capture_step
from diagrams.push_recovery import push_scenario

FIGURES = {"capture_step.png": ("forward", 50.0), "crossover_step.png": ("lateral", 20.0),
           "follow_up_step.png": ("lateral", 26.0)}


def render(name: str, direction: str, impulse: float) -> Path:
    scenario = push_scenario("experiment1", direction, impulse, stabilizer=True, settle=3.5)
    result = simulate(MakeHumanoidDiagram(scenario))
    out = Path(__file__).parent / name
    plot_capture_step(result.log, out, title=scenario.description + (" - fell" if result.fell else ""))
    return out


def main():
    for name, (direction, impulse) in FIGURES.items():
        print(f"wrote {render(name, direction, impulse)}")


if __name__ == "__main__":
    main()
