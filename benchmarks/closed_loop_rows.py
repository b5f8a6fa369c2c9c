"""Table III's rows for named methods on one maze, through the table's own trial cache.

    python benchmarks/closed_loop_rows.py [MAZE] [--methods ltldog_s_tracked_walls ...] [--profile laptop] [--sets test] [--shard K N] [--replan first_plan=planner ...] [--posterior candidates=2 ...] [--csv results/closed_loop_umaze_laptop.csv]

`ltl_table.maze_trials` plans the profile's formula sets with Table III's protocol (its starts,
noise and trials per formula; closed-loop methods with its replanning planner), so the rows are
the ones `make table3 CLOSED_LOOP=1` prints for these methods, and that notebook later reads
the cached trials instead of planning again. One markdown row per method and set, exact LTLf.
`--replan FIELD=VALUE` and `--posterior FIELD=VALUE` change fields of the profile's `replan` and
`posterior` sections.
"""
from __future__ import annotations

import argparse
import ast
import time
from pathlib import Path

import pandas as pd
import torch

from ltldog.experiments.ltl_table import maze_trials, table
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.run import Run
from ltldog.integrity import verified_file

METRICS = ("rollout_sat", "planning_sat", "goal_reached", "wall_cross", "reward", "evaluations")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maze", nargs="?", default="umaze")
    ap.add_argument("--methods", nargs="+", default=["ltldog_s_tracked_walls", "ltldog_s_tracked_walls_replan"])
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--sets", nargs="+", default=None, help="formula sets (default both: train test)")
    ap.add_argument("--shard", nargs=2, type=int, default=(0, 1), metavar=("K", "N"),
                    help="plan formulas K, K + N, ... only (N processes side by side; cached per shard)")
    ap.add_argument("--replan", nargs="+", default=[], metavar="FIELD=VALUE",
                    help="override fields of the profile's replan section, e.g. first_plan=planner")
    ap.add_argument("--posterior", nargs="+", default=[], metavar="FIELD=VALUE",
                    help="override fields of the profile's posterior section, e.g. candidates=2")
    ap.add_argument("--csv", default=None, help="also write the rows in the tidy schema to this CSV")
    args = ap.parse_args()
    profile = get_profile(args.profile)
    for section in ("replan", "posterior"):
        if getattr(args, section):
            profile = profile.override(**{section: dict(_field(item) for item in getattr(args, section))})
    run = Run(profile)
    print(f"{args.maze}, profile {args.profile}, replan {profile.replan}, candidates {profile.posterior.candidates}, {torch.get_num_threads()} torch threads\n")
    print("| method | formulas | " + " | ".join(METRICS) + " | minutes |\n|---|---|" + "---|" * (len(METRICS) + 1))
    tidy = []
    for method in args.methods:
        start = time.perf_counter()
        tidy.append(table(maze_trials(run, args.maze, [method], formula_sets=args.sets, shard=tuple(args.shard))))
        result = tidy[-1].set_index(["formulas", "metric"])["mean"]
        minutes = (time.perf_counter() - start) / 60
        for set_name in result.index.get_level_values(0).unique():
            cells = " | ".join(f"{result[(set_name, m)]:.1f}" for m in METRICS)
            print(f"| {method} | {set_name} | {cells} | {minutes:.1f} |", flush=True)
    if args.csv:
        with verified_file(Path(args.csv), record=False) as tmp:
            pd.concat(tidy, ignore_index=True).to_csv(tmp, index=False)


def _field(item: str) -> tuple[str, object]:
    """FIELD=VALUE -> (field, value): a Python literal, else the string."""
    name, sep, text = item.partition("=")
    if not sep:
        raise SystemExit(f"--replan and --posterior take FIELD=VALUE, got {item!r}")
    try:
        return name, ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return name, text


if __name__ == "__main__":
    main()
