"""Maze2d-Large avoidance: LTLDoG-R / LTLDoG-S guidance scales on starts that Table I does not use.

    python benchmarks/avoid_sweep.py N r:SCALE [s:SCALE ...]   (laptop profile, seed-0 models)

The starts are `avoid_starts(maze, N, seed=1000)` (Table I draws from its own seed stream), so
a scale chosen here is not chosen on the table's trials. Prints planning satisfaction, goal
reaching and wall crossing per setting.
"""
import dataclasses, json, sys, time

from ltldog.experiments import maze_planning as mp
from ltldog.experiments.avoid_table import AVOID_FORMULA, avoid_planner, avoid_starts, avoid_task
from ltldog.experiments.methods import PosteriorGuidance, posterior_guides
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.run import Run
from ltldog.experiments.value_model import ensure_value_model, learned_guides, value_model_spec
from ltldog.ltl import parse

P = get_profile("laptop")
n = int(sys.argv[1])
planner = avoid_planner(Run(P, progress=False))
maze = planner.maze
starts = avoid_starts(maze, n, seed=1000)
per_row = [parse(AVOID_FORMULA)] * n
for setting in sys.argv[2:]:
    kind, scale = setting.split(":")
    if kind == "r":
        model = ensure_value_model(value_model_spec(P, avoid_task()), progress=False)
        guide = learned_guides(model, maze, per_row, dataclasses.replace(P.learned, scale=float(scale)))
    else:
        post = P.posterior
        guide = posterior_guides(planner, per_row, PosteriorGuidance(float(scale), post.n_guide_steps, post.t_stopgrad,
                                                                     False, "ltlf", False))
    t = time.perf_counter()
    plans = planner.plan(starts, guide, seed=0)
    print(json.dumps({"setting": setting, "planning_sat": float(mp.satisfaction(maze, plans, per_row)["exact"].mean() * 100),
                      "goal_reached": float(mp.reaches_goal(maze, plans).mean() * 100),
                      "wall_cross": float(mp.crosses_wall(maze, plans).mean() * 100),
                      "seconds": round(time.perf_counter() - t, 1)}), flush=True)
