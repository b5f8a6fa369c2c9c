"""What separates LTLDoG-S tracked's plans from their rollouts: the point-mass model's error, or
plans whose own predicted trace does not satisfy the formula.

    python benchmarks/tracked_gap.py [MAZE] [--profile laptop] [--formulas 40] [--method ltldog_s_tracked]
        [--posterior F=V ...] [--tuning] [--model tracked|tracked_walls]

The profile's planner plans the first `--formulas` of each Table III formula set from seeded
random starts (as `replan_sweep.py`: starts seed 7, noise seed 11) with the method's guide;
each plan is then read two ways: the trace the guide optimised (C1's positions under the
fitted linear point-mass model, `control.c1_tracked`; `--model tracked_walls`: the same
model stopped by the walls, `control.WallBounds`), and the MuJoCo rollout of C1 (the
table's rollout). One row per set: satisfaction (exact LTLf) of the predicted and the executed
trace, how often they disagree in each direction, and how far the executed positions stray from
the predicted ones (per episode the largest distance, world units: median / 90%). `--posterior`
changes LTLDoG-S's fields (e.g. n_guide_steps=20, or candidates=5 for the selecting methods); `--tuning` plans formulas outside the
evaluation sets instead (`ltl_table.tuning_formulas`), to choose a setting on.
"""
from __future__ import annotations

import argparse

import numpy as np
import torch

from ltldog.experiments import maze_planning as mp
from ltldog.experiments.ltl_table import evaluation_formulas, tuning_formulas
from ltldog.experiments.methods import guidance, method_guides, method_selection
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.profiles import parse_fields as fields
from ltldog.experiments.value_model import Task
from ltldog.ltl import check


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maze", nargs="?", default="umaze")
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--formulas", type=int, default=40)
    ap.add_argument("--method", default="ltldog_s_tracked")
    ap.add_argument("--posterior", nargs="*", default=[], help="LTLDoG-S fields, e.g. n_guide_steps=20")
    ap.add_argument("--tuning", action="store_true", help="formulas outside the evaluation sets")
    ap.add_argument("--model", default="tracked", choices=["tracked", "tracked_walls"],
                    help="the prediction the plans are read with: C1 under the linear model, or with the walls")
    args = ap.parse_args()
    profile = get_profile(args.profile).override(posterior=fields(args.posterior))
    planner = ensure_planner(profile, args.maze, progress=False)
    maze, props = planner.maze, list(planner.maze.regions)
    sets = evaluation_formulas(profile, maze)
    settings = guidance(args.method, profile, Task(args.maze, "ltl", tuple(sets["train"])))
    if args.tuning:
        sets = {"tuning": tuning_formulas(profile, maze, args.formulas)}
    print(f"{args.maze}, {args.method}, read with {args.model}, posterior {fields(args.posterior)}, {args.formulas} formulas per set, "
          f"{torch.get_num_threads()} threads\n")
    print("| formulas | predicted trace sat % [95%] | rollout sat % [95%] | predicted yes, rollout no % | "
          "predicted no, rollout yes % | rollout off the prediction: median / 90% |\n|---|---|---|---|---|---|")
    for set_name in sets:
        formulas = sets[set_name][: args.formulas]
        starts = mp.random_starts(maze, len(formulas), seed=7)
        plans = planner.plan(starts, method_guides(settings, planner, formulas, progress=False)[0], seed=11,
                             select=method_selection(settings, planner, formulas))
        with torch.no_grad():
            predicted = planner.trace(planner.normalised(plans), args.model).numpy()
        rolled = mp.execute(maze, plans, stride=planner.stride)
        executed = np.stack([r.states[: predicted.shape[1], :2] for r in rolled])
        sat_model = check(formulas, maze.label(torch.as_tensor(predicted)).numpy() > 0, props)
        sat_rollout = check(formulas, np.stack([r.labels for r in rolled]) > 0, props)
        off = np.linalg.norm(executed - predicted[:, : executed.shape[1]], axis=-1).max(1)
        lo_m, hi_m = mp.wilson(int(sat_model.sum()), len(formulas))
        lo_r, hi_r = mp.wilson(int(sat_rollout.sum()), len(formulas))
        print(f"| {set_name} ({len(formulas)}) | {100 * sat_model.mean():.0f} [{lo_m:.0f}, {hi_m:.0f}] | "
              f"{100 * sat_rollout.mean():.0f} [{lo_r:.0f}, {hi_r:.0f}] | {100 * (sat_model & ~sat_rollout).mean():.0f} | "
              f"{100 * (~sat_model & sat_rollout).mean():.0f} | {np.median(off):.2f} / {np.quantile(off, 0.9):.2f} |",
              flush=True)


if __name__ == "__main__":
    main()
