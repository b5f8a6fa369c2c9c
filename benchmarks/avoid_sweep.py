"""Maze2d-Large avoidance: LTLDoG-R / LTLDoG-S guidance scales on starts that Table I does not use.

    python benchmarks/avoid_sweep.py N r:SCALE [s:SCALE ...]   (laptop profile, seed-0 models)

The starts are `avoid_starts(maze, N, seed=1000)` (Table I draws with seed 5), so a scale
chosen here is not chosen on the table's trials. Prints planning satisfaction, goal reaching
and wall crossing per setting.
"""
import json, sys, time

from ltldog.experiments import maze_planning as mp
from ltldog.experiments.avoid_table import AVOID_FORMULA, MAZE, avoid_formulas, avoid_starts
from ltldog.experiments.planner import ensure_model
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.regressor import ensure_regressor, learned_guides, task_maze
from ltldog.ltl import parse

P = get_profile("laptop")
n = int(sys.argv[1])
maze = task_maze(MAZE, "avoid")
diffusion, normalizer = ensure_model(P, MAZE, 0, progress=False)
starts = avoid_starts(maze, n, seed=1000)
per_row = [parse(AVOID_FORMULA)] * n
for setting in sys.argv[2:]:
    kind, scale = setting.split(":")
    if kind == "r":
        model = ensure_regressor(P, MAZE, avoid_formulas(), 0, regions="avoid", progress=False)
        guide = learned_guides(model, maze, per_row, scale=float(scale), n_guide_steps=P.guide_steps,
                               t_stopgrad=P.guide_t_stopgrad)
    else:
        guide = mp.posterior_guides(maze, normalizer, per_row, scale=float(scale), n_guide_steps=P.guide_steps,
                                    t_stopgrad=P.guide_t_stopgrad)
    t = time.perf_counter()
    plans = mp.plan(diffusion, normalizer, maze, starts, guide=guide, n_steps=P.sampling_steps, seed=0)
    print(json.dumps({"setting": setting, "planning_sat": float(mp.satisfaction(maze, plans, per_row)["exact"].mean() * 100),
                      "goal_reached": float(mp.reaches_goal(maze, plans).mean() * 100),
                      "wall_cross": float(mp.crosses_wall(maze, plans).mean() * 100),
                      "seconds": round(time.perf_counter() - t, 1)}), flush=True)
