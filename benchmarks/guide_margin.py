"""Does a satisfaction margin close the plan-to-rollout gap? LTLDoG-S (recomputed gradient,
scale 1) guiding until the formula value exceeds a margin (`PosteriorGuide.margin`, world units).

    python benchmarks/guide_margin.py [--formulas 40] [--margins 0 0.1 0.2 0.3] [--trace path] [--tuning]

The shipped U-Maze laptop planner, the first `--formulas` Table III training formulas (`--tuning`:
formulas outside the evaluation sets, `ltl_table.tuning_formulas`) from seeded random starts,
guiding the value of the knots (`--trace`: "path", the planned path; "tracked", C1's execution of
it under a point-mass model; `Planner.formula_value`), the same noise for every margin (and unguided Diffuser first); one
markdown row per margin: exact satisfaction of the plans and of their C1 rollouts, how far C1's
rollout strays from the upsampled plan (its largest distance per episode: median and 90th
percentile), plans crossing a wall and reaching the goal; "path sat" judges the planned path
(the knots interpolated to every raw step, what C1 tracks).
"""
from __future__ import annotations

import argparse

import numpy as np

from ltldog.experiments import maze_planning as mp
from ltldog.experiments.ltl_table import evaluation_formulas, tuning_formulas
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile
from ltldog.guidance import PosteriorGuide
from ltldog.ltl import check


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--formulas", type=int, default=40)
    ap.add_argument("--margins", type=float, nargs="+", default=[0.0, 0.1, 0.2, 0.3])
    ap.add_argument("--trace", default="knots", help="what the guide judges: knots, path or tracked")
    ap.add_argument("--tuning", action="store_true", help="formulas outside the evaluation sets")
    args = ap.parse_args()
    profile = get_profile("laptop")
    planner = ensure_planner(profile, "umaze", progress=False)
    formulas = (tuning_formulas(profile, planner.maze, args.formulas) if args.tuning
                else evaluation_formulas(profile, planner.maze)["train"][: args.formulas])
    starts = mp.random_starts(planner.maze, len(formulas), seed=7)
    props = list(planner.maze.regions)
    print("| margin | plan sat % | path sat % | rollout sat % | rollout off the plan: median / 90% | plans crossing a wall % | "
          "plans reaching the goal % |\n|---|---|---|---|---|---|---|")
    for margin in [None, *args.margins]:
        def guide(index, margin=margin):
            return PosteriorGuide(planner.formula_value([formulas[i] for i in index], trace=args.trace), scale=1.0,
                                  recompute=True, margin=margin)
        plans = planner.plan(starts, None if margin is None else guide, seed=11)
        rolled = mp.execute(planner.maze, plans, stride=planner.stride)
        raw = mp.upsample_plans(plans, planner.stride)  # (B, T, 4), T <= the episode's states
        off = np.array([np.linalg.norm(r.states[: raw.shape[1], :2] - path[:, :2], axis=1).max()
                        for r, path in zip(rolled, raw)])
        planned = check(formulas, planner.maze.label(plans[..., :2]).numpy() > 0, props)
        on_path = check(formulas, planner.maze.label(raw[..., :2]).numpy() > 0, props)
        executed = check(formulas, np.stack([r.labels for r in rolled]) > 0, props)
        print(f"| {'unguided' if margin is None else f'{margin:g}'} | {100 * planned.mean():.0f} | "
              f"{100 * on_path.mean():.0f} | {100 * executed.mean():.0f} | {np.median(off):.2f} / {np.quantile(off, 0.9):.2f} | "
              f"{100 * mp.crosses_wall(planner.maze, plans).mean():.0f} | "
              f"{100 * mp.reaches_goal(planner.maze, plans).mean():.0f} |", flush=True)


if __name__ == "__main__":
    main()
