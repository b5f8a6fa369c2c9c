"""Closed-loop LTL execution against the open-loop plan: rollout satisfaction (exact LTLf),
reward and planning cost per episode, over replan periods, warm-start depths and horizon policies.

    python benchmarks/replan_sweep.py MAZE [--planner F=V ...] [--train F=V ...] [--steps N] [--posterior F=V ...]
        [--method ltldog_s_recompute] [--formulas 40] [--periods 32 64 128] [--depths 0.25 0.5 1] [--horizons fixed remaining]

The planner is the laptop (`--profile`) profile's with the named fields changed (and `--steps` training steps
for MAZE), from the artifact cache (trained if missing). Each formula set (the profile's training
and held-out formulas, the first `--formulas` of each) is planned once from seeded random starts;
every variant uses the same starts and noise. One row per variant and set: rollout satisfaction
and goal reached at the episode's end (%, 95% Wilson), reward per episode, denoiser evaluations
and planning seconds per episode, and the cost relative to the open-loop plan.
"""
from __future__ import annotations

import argparse
import itertools
import time

import numpy as np
import torch

from ltldog.experiments import maze_planning as mp
from ltldog.experiments.ltl_table import evaluation_formulas
from ltldog.experiments.methods import guidance, method_guides
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.profiles import parse_fields as fields
from ltldog.experiments.replan import EvaluationCounter, ReplanConfig, replan_episodes
from ltldog.experiments.value_model import Task
from ltldog.ltl import check


def pct(hits: np.ndarray) -> str:
    lo, hi = mp.wilson(int(hits.sum()), len(hits))
    return f"{100 * hits.mean():.0f} [{lo:.0f}, {hi:.0f}]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maze")
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--planner", nargs="*", default=[])
    ap.add_argument("--train", nargs="*", default=[])
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--posterior", nargs="*", default=[], help="LTLDoG-S fields, e.g. scale_recompute=2")
    ap.add_argument("--method", default="ltldog_s_recompute")
    ap.add_argument("--formulas", type=int, default=40)
    ap.add_argument("--periods", type=int, nargs="+", default=[32, 64, 128])
    ap.add_argument("--depths", type=float, nargs="+", default=[0.25, 0.5, 1.0])
    ap.add_argument("--horizons", nargs="+", default=["pinned"], help="of configs.HORIZON_POLICIES")
    args = ap.parse_args()
    laptop = get_profile(args.profile)
    train = fields(args.train)
    if args.steps:
        train["steps"] = {**laptop.planner_train.steps, args.maze: args.steps}
    profile = laptop.override(planner=fields(args.planner), planner_train=train, posterior=fields(args.posterior))
    planner = ensure_planner(profile, args.maze, progress=False)
    sets = evaluation_formulas(profile, planner.maze)
    settings = guidance(args.method, profile, Task(args.maze, "ltl", tuple(sets["train"])))
    guides = lambda now, fs: method_guides(settings, now, fs, progress=False)[0]  # noqa: E731
    props = list(planner.maze.regions)
    print(f"{args.maze}, {args.method}, planner {fields(args.planner)} {train}, posterior {fields(args.posterior)}, "
          f"{torch.get_num_threads()} threads\n")
    print("| formulas | execution | rollout sat % [95%] | goal at end % [95%] | reward | evaluations / episode | "
          "planning s / episode | cost vs open loop |\n|---|---|---|---|---|---|---|---|")
    for set_name in ("train", "test"):
        formulas = sets[set_name][: args.formulas]
        starts = mp.random_starts(planner.maze, len(formulas), seed=7)
        counter, tic = EvaluationCounter(planner), time.perf_counter()
        plans = planner.plan(starts, guides(planner, formulas), seed=11)
        seconds, evals = (time.perf_counter() - tic) / len(formulas), counter.rows / len(formulas)
        counter.close()
        rolled = mp.execute(planner.maze, plans, stride=planner.stride)
        labels = np.stack([r.labels for r in rolled]) > 0
        end = np.array([np.linalg.norm(r.states[-1, :2] - planner.maze.goal_xy) <= 0.5 for r in rolled])
        reward = np.mean([r.total_reward for r in rolled])
        print(f"| {set_name} | open loop | {pct(check(formulas, labels, props))} | {pct(end)} | {reward:.0f} | "
              f"{evals:.0f} | {seconds:.2f} | 1.0x |", flush=True)
        for period, depth, horizon in itertools.product(args.periods, args.depths, args.horizons):
            out = replan_episodes(planner, starts, formulas, guides, ReplanConfig(period, depth, horizon), seed=11)
            end = np.linalg.norm(out.states[:, -1, :2] - planner.maze.goal_xy, axis=1) <= 0.5
            print(f"| {set_name} | every {period} steps, warm {depth:g}, {horizon} horizon ({out.replans} replans) | "
                  f"{pct(out.satisfied)} | {pct(end)} | {out.rewards.sum(1).mean():.0f} | {out.evaluations:.0f} | "
                  f"{out.seconds:.2f} | {out.evaluations / evals:.1f}x |", flush=True)


if __name__ == "__main__":
    main()
