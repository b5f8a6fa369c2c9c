"""Train a laptop planner with changed training fields and measure its unguided plans
(100 random starts: goal reached, wall crossings), to size the `laptop` profile.

    OMP_NUM_THREADS=1 python benchmarks/train_diagnostic.py MAZE FIELD=VALUE ...
    e.g. ... medium lr=1e-3 warmup=200 steps=7000      (fields of the profile's `planner_train`)
"""
import json, sys, time
import torch
from ltldog.envs import maze2d
from ltldog.experiments import maze_planning as mp
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile

maze_name, changes = sys.argv[1], dict(a.split("=") for a in sys.argv[2:])
P = get_profile("laptop")
T = P.planner_train
parse = lambda k, v: (v == "1") if isinstance(getattr(T, k), bool) else type(getattr(T, k))(v)  # noqa: E731
fields = {k: parse(k, v) for k, v in changes.items() if k != "steps"}
if "steps" in changes:
    fields["steps"] = {**T.steps, maze_name: int(changes["steps"])}
P = P.override(planner_train=fields)
t = time.perf_counter()
planner = ensure_planner(P, maze_name, 0, progress=False)
train_s = time.perf_counter() - t
maze = maze2d.make(maze_name)
plans = planner.plan(mp.random_starts(maze, 100, seed=1), seed=0)
print(json.dumps({"maze": maze_name, **changes, "threads": torch.get_num_threads(),
                  "train_seconds": round(train_s), "goal_reached": float(mp.reaches_goal(maze, plans).mean() * 100),
                  "wall_cross": float(mp.crosses_wall(maze, plans).mean() * 100)}), flush=True)
