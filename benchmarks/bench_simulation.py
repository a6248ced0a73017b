"""Benchmark of whole runs against the plant alone: ``foot-teleop bench`` as a script.

Run: ``python benchmarks/bench_simulation.py [--duration 5] [--scenarios NAME ...]``. Prints,
per shipped scenario, the real-time factor of the full diagram and of the plant alone
(measured one after the other in this process), their ratio, and each controller's median
and 99th percentile wall time per 5 ms tick (``diagrams/bench.py``).
"""
import sys

from diagrams.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
