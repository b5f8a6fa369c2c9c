"""Unguided laptop plans from 100 random starts per maze: share whose last free knot is within
0.5 of the goal, share whose path crosses a wall, and the sampling time.

    python benchmarks/unguided_plans.py [MAZE ...]   (default: all three)
"""
import json, sys, time
from ltldog.envs import maze2d
from ltldog.experiments import maze_planning as mp
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile
P = get_profile("laptop")
for name in sys.argv[1:] or maze2d.NAMES:
    planner = ensure_planner(P, name, 0, progress=False)
    maze = planner.maze
    starts = mp.random_starts(maze, 100, seed=1)
    t = time.perf_counter()
    plans = planner.plan(starts, seed=0)
    sec = time.perf_counter() - t
    print(json.dumps({"maze": name, "knots": planner.knots, "goal_reached": float(mp.reaches_goal(maze, plans).mean() * 100),
                      "wall_cross": float(mp.crosses_wall(maze, plans).mean() * 100), "seconds_100_plans": round(sec, 1)}), flush=True)
