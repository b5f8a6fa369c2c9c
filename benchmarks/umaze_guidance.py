"""Issue-4 measurement: Diffuser vs LTLDoG-S variants on U-Maze over the 200-formula
Until_1_2_1_1 set at the laptop profile (planning and rollout satisfaction, both readings,
wall crossings, goal reaching, reward, sampling time). One JSON row per method.

    python benchmarks/umaze_guidance.py TRIALS METHOD:SCALE:RECOMPUTE [...]
    e.g. python benchmarks/umaze_guidance.py 5 diffuser:0:0 ltldog_s:10:0 ltldog_s_recompute:20:1
"""
import json, sys, time
import numpy as np
from ltldog.envs import maze2d
from ltldog.experiments import maze_planning as mp
from ltldog.experiments.planner import ensure_model
from ltldog.experiments.profiles import get_profile
from ltldog.ltl import formula_set
P = get_profile("laptop"); maze = maze2d.make("umaze")
d, norm = ensure_model(P, "umaze", 0, progress=False)
n_trials = int(sys.argv[1])
formulas = formula_set("Until_1_2_1_1", list(maze.regions), 200, seed=0)
per = [f for f in formulas for _ in range(n_trials)]
starts = mp.random_starts(maze, len(per), seed=2)
trial = np.tile(np.arange(n_trials), 200)
for spec in sys.argv[2:]:
    name, scale, recompute = spec.split(":")
    guide = None if name == "diffuser" else mp.posterior_guides(
        maze, norm, per, scale=float(scale), recompute=recompute == "1")
    t = time.perf_counter()
    plans = mp.plan(d, norm, maze, starts, guide=guide, seed=0)
    sec = time.perf_counter() - t
    sat = mp.satisfaction(maze, plans, per)
    ex = mp.execute(maze, plans, "C1", stride=P.stride)
    rs = mp.satisfaction(maze, np.stack([r.states for r in ex]), per)
    m = {"planning_sat": sat["exact"], "planning_sat_dtl": sat["dtl"], "rollout_sat": rs["exact"],
         "rollout_sat_dtl": rs["dtl"], "wall_cross": mp.crosses_wall(maze, plans),
         "goal_reached": mp.reaches_goal(maze, plans)}
    row = {"method": name, "scale": float(scale), "recompute": recompute == "1", "n_plans": len(per),
           "sampling_seconds": round(sec, 1),
           "reward": float(np.mean([r.total_reward for r in ex]))}
    for k, v in m.items():
        g = [100 * v[trial == j].mean() for j in range(n_trials)]
        row[k] = round(float(np.mean(g)), 1); row[k + "_std"] = round(float(np.std(g)), 1)
    print(json.dumps(row), flush=True)
