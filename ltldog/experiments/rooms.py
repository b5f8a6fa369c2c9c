"""The rooms study: the paper's robot-navigation table (goal and LTLf satisfaction in a lab and
an office) in simulation (`ltldog.envs.rooms`).

Each room gets its own planner, trained as the profile's Maze2d planner on the room's streams
(`room_profile`). The paper's four GPT-4 formula kinds are instantiated over every pair of the
room's regions that makes sense (`room_formulas`):

    always_not    G !a                 every region
    visit_all     F a & F b            every unordered pair
    sequence      F(a & F b)           every ordered pair
    avoid_until   !b U a               every ordered pair

Goals are `rooms.goals` seeded free cells outside the regions (`room_goals`), and each
(formula, goal) is planned from `rooms.trials` random starts outside the regions; plans are
executed by controller C1 (`ltl_table.maze_trials`, cached). `room_result` makes the tidy
rows of what the paper reports: goal reaching and satisfaction per room, method and formula
kind, and over the paper's two task groups (obstacle avoidance = always_not, temporal
behaviours = the rest); `task_summary` its appendix table and overall figure.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from itertools import combinations, permutations
from multiprocessing import get_context
from typing import Sequence

import numpy as np
import pandas as pd
import torch

from ..envs.maze2d import Maze
from ..envs.rooms import ROOMS
from ..ltl import Formula, parse
from . import seeds
from .configs import for_maze
from .ltl_table import maze_trials
from .trials import group_rows
from .profiles import Profile
from .run import Run

KINDS = ("always_not", "visit_all", "sequence", "avoid_until")
METHODS = ("diffuser", "ltldog_s", "ltldog_s_path", "ltldog_s_tracked")


def room_profile(profile: Profile, room: str) -> Profile:
    """`profile` with the room's data streams, horizon and training length (its `rooms`
    section) as the per-maze values of its data, planner and planner-training sections."""
    if room not in profile.rooms.streams:
        raise ValueError(f"profile {profile.name!r} has no streams for room {room!r} "
                         f"(it has {sorted(profile.rooms.streams)})")
    config = for_maze(profile.rooms, room)  # the room's streams (and steps, if given per room)
    streams = tuple(int(n) for n in config.streams)
    return profile.override(data={"steps": {room: sum(streams)}, "streams": {room: streams}},
                            planner={"horizon_steps": {room: config.horizon_steps}},
                            planner_train={"steps": {room: config.train_steps}})


def room_formulas(maze: Maze) -> dict[str, list[Formula]]:
    """The four kinds over the room's regions, {kind: formulas}."""
    props = list(maze.regions)
    return {
        "always_not": [parse(f"G !{a}") for a in props],
        "visit_all": [parse(f"F {a} & F {b}") for a, b in combinations(props, 2)],
        "sequence": [parse(f"F ({a} & F {b})") for a, b in permutations(props, 2)],
        "avoid_until": [parse(f"!{b} U {a}") for a, b in permutations(props, 2)],
    }


def room_goals(profile: Profile, maze: Maze, seed: int = 0) -> list[tuple[int, int]]:
    """`rooms.goals` distinct free cells outside the regions' cells, seeded per room."""
    taken = maze.region_cells()
    cells = [c for c in maze.free_cells if c not in taken]
    if profile.rooms.goals > len(cells):
        raise ValueError(f"room {maze.name!r} has {len(cells)} goal cells; cannot draw {profile.rooms.goals}")
    rng = np.random.default_rng(seeds.stream(seed, "starts", "room goals", maze.name))
    return [cells[k] for k in rng.choice(len(cells), size=profile.rooms.goals, replace=False)]


def room_trials(profile: Profile, room: str, methods: Sequence[str] = METHODS, *, seed: int = 0,
                progress: bool = False) -> pd.DataFrame:
    """One row per trial (`ltl_table.maze_trials`' columns, `formulas` the kind) and its goal
    cell (`goal_row`, `goal_col`), for every method, kind and goal of the room. Each (method,
    goal) plans all its formulas and starts in one batch (`maze_trials`, cached)."""
    run = Run(room_profile(profile, room), seed=seed, progress=progress)
    maze = run.planner(room).maze
    kinds = room_formulas(maze)
    kind_of = {str(f): kind for kind, formulas in kinds.items() for f in formulas}
    every = {"rooms": [f for formulas in kinds.values() for f in formulas]}  # one batch per (method, goal)
    frames = []
    for goal in room_goals(profile, maze, seed):
        part = maze_trials(run, room, methods, n_trials=profile.rooms.trials, sets=every, goal_cell=goal)
        frames.append(part.assign(formulas=part["formula"].map(kind_of), goal_row=goal[0], goal_col=goal[1]))
    return pd.concat(frames, ignore_index=True)


def rooms_trials(profile: Profile, rooms: Sequence[str], methods: Sequence[str] = METHODS, *, seed: int = 0,
                 workers: int = 1) -> pd.DataFrame:
    """`room_trials` of every room and method, the (room, method) pairs spread over `workers`
    one-thread processes (a second process does more than a second thread on small batches).
    Each pair caches its own trials, so the rows do not depend on `workers` when the calling
    process also runs at one thread (guided rows differ by rounding between thread counts)."""
    jobs = [(profile, room, method, seed) for room in rooms for method in methods]
    if workers <= 1:
        return pd.concat([_pair_trials(job) for job in jobs], ignore_index=True)
    with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=get_context("spawn"),
                             initializer=torch.set_num_threads, initargs=(1,)) as pool:
        return pd.concat(list(pool.map(_pair_trials, jobs)), ignore_index=True)


def _pair_trials(job: tuple[Profile, str, str, int]) -> pd.DataFrame:
    profile, room, method, seed = job
    return room_trials(profile, room, [method], seed=seed)


def rollout_goal(trials: pd.DataFrame) -> pd.Series:
    """Whether the executed episode entered the goal region (D4RL's reward is 1 there)."""
    return trials["reward"] > 0


METRICS = ("goal_reached", "rollout_goal", "planning_sat", "planning_sat_path", "rollout_sat", "wall_cross", "reward",
           "evaluations")
TASKS = {"avoid": ("always_not",), "temporal": ("visit_all", "sequence", "avoid_until"), "all": KINDS}


def room_result(trials: pd.DataFrame) -> pd.DataFrame:
    """Tidy rows (DESIGN.md's schema) per room, method and formula set: each kind, the paper's
    two task groups ("avoid": obstacle avoidance, "temporal": temporal behaviours) and "all";
    a group of the protocol is one trial of every (formula, goal)."""
    trials = trials.assign(rollout_goal=rollout_goal(trials))
    rows = []
    for (room, method), part in trials.groupby(["env", "method"], sort=False):
        sets = [(kind, part[part["formulas"] == kind]) for kind in KINDS]
        sets += [(name, part[part["formulas"].isin(kinds)]) for name, kinds in TASKS.items()]
        for name, sub in sets:
            values = {m: sub[m].to_numpy() for m in METRICS}
            rows += group_rows(values, sub["trial"].to_numpy(), env=room, method=method, formulas=name,
                               seed=int(sub["seed"].iloc[0]))
    return pd.DataFrame(rows)[["env", "method", "formulas", "metric", "mean", "std", "n_groups", "seed"]]


def task_summary(result: pd.DataFrame, metric: str = "planning_sat_path") -> pd.DataFrame:
    """The paper's appendix table and its overall figure: `metric` per room and task group
    (avoid, temporal) for each method, and mean +- std over those (room, task) cells (the
    paper, on its generated plans: LTLDoG-S 85.8 +- 14.0, Diffuser 2.9 +- 5.4)."""
    part = result[(result["metric"] == metric) & result["formulas"].isin(["avoid", "temporal"])]
    cells = part.pivot_table(index=["method", "formulas"], columns="env", values="mean", sort=False)
    overall = part.groupby("method", sort=False)["mean"].agg(mean="mean", std=lambda v: float(np.std(v)))
    return cells.join(overall.rename(columns={"mean": "overall mean", "std": "overall std"}), on="method").round(1)


__all__ = ["KINDS", "METHODS", "ROOMS", "room_formulas", "room_goals", "room_profile", "room_result", "room_trials",
           "rooms_trials", "task_summary"]
