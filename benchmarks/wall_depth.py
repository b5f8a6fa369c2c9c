"""How deep unguided plans go into the walls: corner cuts or plans through a wall?

    python benchmarks/wall_depth.py MAZE:STEPS[:COOLDOWN] ... [--starts 100]
    e.g. ... medium:18000 medium:22000:4000 large:10000

Each named planner is the laptop profile's with that many training steps (and a cool-down of
COOLDOWN steps at the end), from the artifact cache (trained if missing). From `--starts`
random starts (the planner check's), one markdown row per planner: the share of plans crossing
a wall, the quartiles and maximum of the crossing plans' depth (`maze_planning.wall_depth`, in
cells: 0.5 is the middle of a one-cell wall), and the share crossing deeper than 0.1 and 0.25.
"""
from __future__ import annotations

import argparse

import numpy as np

from ltldog.experiments import maze_planning as mp
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("planners", nargs="+", help="MAZE:STEPS[:COOLDOWN]")
    ap.add_argument("--starts", type=int, default=100)
    args = ap.parse_args()
    base = get_profile("laptop")
    print("| planner | cross % | depth of crossing plans: 25% / 50% / 75% / max | deeper than 0.1 % | "
          "deeper than 0.25 % |\n|---|---|---|---|---|")
    for name in args.planners:
        maze, steps, *cool = name.split(":")
        train = {"steps": {**base.planner_train.steps, maze: int(steps)}, "checkpoint_every": 2000,
                 "eval_every": 2000, **({"cooldown": int(cool[0])} if cool else {})}
        planner = ensure_planner(base.override(planner_train=train), maze, progress=False)
        plans = planner.plan(mp.random_starts(planner.maze, args.starts, seed=1), seed=0)
        depth, cross = mp.wall_depth(planner.maze, plans), mp.crosses_wall(planner.maze, plans)
        quart = " / ".join(f"{q:.2f}" for q in np.quantile(depth[cross], [0.25, 0.5, 0.75, 1.0])) if cross.any() else "-"
        print(f"| {name} | {100 * cross.mean():.0f} | {quart} | {100 * (depth > 0.1).mean():.0f} | "
              f"{100 * (depth > 0.25).mean():.0f} |", flush=True)


if __name__ == "__main__":
    main()
