"""Why controller C2 reaches no goal: its speed and reward on feasible plans, by waypoint spacing.

    python benchmarks/c2_speed.py [N] [MAZE]    (laptop profile, unguided plans, default 20 umaze)

Rolls the same unguided plans out with C1 and with C2 (a) on raw-step waypoints (the knots
interpolated to every simulator step, what the tables do), (b) on the knots themselves, and
(c) on raw-step waypoints with other gains (C2Config's p_gain 30 is the tables' law since
this study; p_gain 10, `GENTLE_C2`, the one before). Prints one JSON row per variant:
reward, share of rollouts ending within 0.5 of the goal, mean speed, and the mean distance
from the rollout to the planned path (tracking error).
"""
import json
import sys

import numpy as np

from ltldog.envs import maze2d
from ltldog.envs.control import rollout
from ltldog.experiments import maze_planning as mp
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile

n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
name = sys.argv[2] if len(sys.argv) > 2 else "umaze"
P = get_profile("laptop")
maze = maze2d.make(name)
planner = ensure_planner(P, name, 0, progress=False)
plans = planner.plan(mp.random_starts(maze, n, seed=4242), seed=0)
raw = mp.upsample_plans(plans, planner.stride)
variants = {"C1, raw-step waypoints (tables)": (raw, "C1", {}),
            "C2, raw-step waypoints, p_gain 10": (raw, "C2", {"p_gain": 10.0}),
            "C2, knots as waypoints, p_gain 10": (plans, "C2", {"p_gain": 10.0}),
            "C2, raw-step waypoints, p_gain 10, d_gain 0.3": (raw, "C2", {"p_gain": 10.0, "d_gain": 0.3}),
            "C2, raw-step waypoints, p_gain 30 (tables)": (raw, "C2", {"p_gain": 30.0}),
            "C2, raw-step waypoints, p_gain 30, threshold 0.2": (raw, "C2", {"p_gain": 30.0, "threshold": 0.2})}
env = maze.env()
for label, (waypoints, controller, kwargs) in variants.items():
    runs = [rollout(maze, p, controller, seed=k, env=env, **kwargs) for k, p in enumerate(waypoints)]
    speed = np.mean([np.linalg.norm(r.states[:, 2:], axis=1).mean() for r in runs])
    track = np.mean([np.linalg.norm(r.states[:, None, :2] - p[None, :, :2], axis=-1).min(1).mean()
                     for r, p in zip(runs, raw)])
    home = np.mean([np.linalg.norm(r.states[-1, :2] - maze.goal_xy) < 0.5 for r in runs])
    print(json.dumps({"maze": name, "variant": label, "reward": round(float(np.mean([r.total_reward for r in runs])), 1),
                      "ends_at_goal": round(100 * float(home), 1), "mean_speed": round(float(speed), 2),
                      "tracking_error": round(float(track), 3)}), flush=True)
env.close()
