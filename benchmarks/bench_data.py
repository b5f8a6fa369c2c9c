"""Time Maze2d data generation (D4RL recipe in gymnasium-robotics) per maze.

    python benchmarks/bench_data.py [--steps umaze=1000000 medium=2000000 large=4000000]

Prints a markdown table: steps, wall seconds, steps/s, goals reached, mean steps per goal.
Defaults are the paper-size streams (D4RL's commonly cited 1M / 2M / 4M steps).
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from ltldog.data.maze2d import generate
from ltldog.envs import maze2d

PAPER_STEPS = {"umaze": 1_000_000, "medium": 2_000_000, "large": 4_000_000}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", nargs="*", default=[f"{k}={v}" for k, v in PAPER_STEPS.items()],
                    help="maze=steps pairs")
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, python {platform.python_version()}, one process")
    print()
    print("| maze | steps | wall (s) | steps/s | goals reached | mean steps per goal |")
    print("|---|---|---|---|---|---|")
    for item in args.steps:
        name, n = item.split("=")
        maze = maze2d.make(name)
        start = time.perf_counter()
        stream = generate(maze, int(n), seed=0, progress=False)
        wall = time.perf_counter() - start
        goals = stream.observations[1:, :2][stream.timeouts]
        pursued = stream.goals[stream.timeouts]
        reached = int((np.linalg.norm(goals - pursued, axis=1) <= 0.1).sum())
        print(f"| {name} | {int(n):,} | {wall:.1f} | {len(stream) / wall:,.0f} | {reached:,} | "
              f"{len(stream) / max(reached, 1):.0f} |", flush=True)


if __name__ == "__main__":
    main()
