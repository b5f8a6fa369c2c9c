"""Choosing the LTLDoG-S scale on formulas outside the evaluation set: 40 Until_1_2_1_1 formulas
not among the 200 of the evaluation (seed 0), 3 trials each, on U-Maze at laptop.

    python benchmarks/guidance_sweep.py SCALE:RECOMPUTE [...]   e.g. 10:0 10:1 30:1
"""
import time, sys, numpy as np, torch
from ltldog.envs import maze2d
from ltldog.experiments import maze_planning as mp
from ltldog.experiments.planner import ensure_model
from ltldog.experiments.profiles import get_profile
from ltldog.ltl import formula_set
P = get_profile("laptop"); maze = maze2d.make("umaze")
d, norm = ensure_model(P, "umaze", 0, progress=False)
props = list(maze.regions)
test = set(formula_set("Until_1_2_1_1", props, 200, seed=0))
tune = [f for f in formula_set("Until_1_2_1_1", props, 390, seed=7) if f not in test][:40]
per = [f for f in tune for _ in range(3)]
starts = mp.random_starts(maze, len(per), seed=99)
specs = [arg.split(":") for arg in sys.argv[1:]]
configs = [("diffuser", None, {})] + [
    (f"S{scale}{'r' if flag == '1' else ''}", float(scale), dict(recompute=flag == "1"))
    for scale, flag in specs]
for name, scale, kw in configs:
    guide = None if scale is None else mp.posterior_guides(maze, norm, per, scale=scale, **kw)
    t = time.perf_counter()
    plans = mp.plan(d, norm, maze, starts, guide=guide, n_steps=P.sampling_steps, seed=0)
    sec = time.perf_counter() - t
    sat = mp.satisfaction(maze, plans, per)
    print(f"{name}: exact {100*sat['exact'].mean():.1f} dtl {100*sat['dtl'].mean():.1f} wall {100*mp.crosses_wall(maze, plans).mean():.1f} goal {100*mp.reaches_goal(maze, plans).mean():.0f} {sec:.1f}s", flush=True)
