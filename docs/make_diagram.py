"""Renders docs/diagram.png: the humanoid diagram without its logger (needs graphviz's `dot`).

    python docs/make_diagram.py
"""
import re
import subprocess
from pathlib import Path

from diagrams.humanoid_diagram import MakeHumanoidDiagram
from diagrams.scenario import load_scenario


def without_loggers(dot: str) -> str:
    """Drops the logger (its VectorLogSink and the Multiplexer ``logged_signals`` that
    feeds it), and the edges into them, from a Drake graphviz string."""
    node = re.compile(r"^s(\d+) \[shape=none.*?^>\];\n", re.S | re.M)
    loggers = [m for m in node.finditer(dot)
               if "<B>VectorLogSink</B>" in m.group(0) or "name=logged_signals" in m.group(0)]
    ids = {m.group(1) for m in loggers}
    for m in loggers:
        dot = dot.replace(m.group(0), "")
    return "\n".join(ln for ln in dot.splitlines()
                     if not any(re.search(rf"-> s{n}:", ln) for n in ids)) + "\n"


def main():
    station = MakeHumanoidDiagram(load_scenario("experiment2"))
    dot = without_loggers(station.diagram.GetGraphvizString(max_depth=1))
    out = Path(__file__).parent / "diagram.png"
    subprocess.run(["dot", "-Tpng", "-Gdpi=80", "-o", str(out)], input=dot.encode(), check=True)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
