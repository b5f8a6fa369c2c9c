"""How well does the shape mixture's value model predict the formula values of shapes it never
saw? Balanced sign accuracy (0.5: a constant guess) and MSE of LTLDoG-R's mixture value models on
validation windows (paths the model never trained on), per formula set of the
shape-generalisation protocol (docs/generalisation.md), by diffusion step. It separates "the value
model does not generalise" from "its gradient does not guide".

    python benchmarks/value_shape_accuracy.py [--profile laptop] [--maze umaze]
        [--methods ltldog_r ltldog_r_until_form ltldog_r_compositional] [--windows 300]
        [--value-train F=V ...] [--value F=V ...] [--generalisation F=V ...]

Each method's value model is read as its guide reads it (the compositional one through its
formulas' atoms), under the protocol's profile (fp32 value models). The field overrides are
generalisation_variants.py's (the same cache keys);
value models missing from the cache are trained first (one thread: set OMP_NUM_THREADS).
"""
from __future__ import annotations

import argparse
import time

import pandas as pd

from ltldog.data.windows import WindowDataset
from ltldog.experiments import value_model as vm
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.generalisation import mixture_task, protocol_profile, shape_sets
from ltldog.experiments.ltl_table import evaluation_formulas
from ltldog.experiments.methods import guidance
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.profiles import parse_fields as fields
from ltldog.envs import maze2d


def accuracy_rows(profile, maze_name: str, method: str, n_windows: int, steps: list[int]) -> list[dict]:
    """One row per (formula set, diffusion step) for `method`'s mixture value model."""
    maze = maze2d.make(maze_name)
    settings = guidance(method, profile, mixture_task(profile, maze))
    model = vm.ensure_value_model(settings.value_model, progress=False)
    windows = WindowDataset(ensure_dataset(profile, maze_name, 0, progress=False), maze,
                            profile.knots(maze_name), profile.planner_for(maze_name).stride)
    val = vm.window_subset(windows.split()[1], n_windows)
    mixture, sets = shape_sets(profile, maze)
    groups = {"mixture (its training formulas)": mixture, **sets,
              **{f"Table III {k}": v for k, v in evaluation_formulas(profile, maze).items()}}
    rows = []
    for name, formulas in groups.items():
        for row in vm.validate(model, windows, maze, formulas, val, steps, compositional=settings.compositional):
            rows.append({"method": method, "formulas": name, **row})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--maze", default="umaze")
    ap.add_argument("--methods", nargs="+", default=["ltldog_r", "ltldog_r_until_form", "ltldog_r_compositional"])
    ap.add_argument("--windows", type=int, default=300, help="validation windows per formula")
    ap.add_argument("--value-train", nargs="*", default=[])
    ap.add_argument("--value", nargs="*", default=[])
    ap.add_argument("--generalisation", nargs="*", default=[])
    args = ap.parse_args()
    profile = protocol_profile(get_profile(args.profile)).override(
        value_train=fields(args.value_train), value=fields(args.value), generalisation=fields(args.generalisation))
    last = profile.planner_for(args.maze).n_diffusion_steps - 1
    steps = [0, last // 4, last // 2, last]
    tic = time.perf_counter()
    rows = pd.DataFrame([r for m in args.methods for r in accuracy_rows(profile, args.maze, m, args.windows, steps)])
    rows["balanced_accuracy"] *= 100
    pd.set_option("display.width", 200)
    for method, part in rows.groupby("method", sort=False):
        table = part.pivot_table(index="formulas", columns="t", values="balanced_accuracy", sort=False).round(1)
        table.insert(0, "satisfied %", part.groupby("formulas", sort=False)["positive_share"].first().mul(100).round(1))
        table["mse, t=0"] = part[part.t == 0].set_index("formulas")["mse"].round(4)
        print(f"\n{method}: balanced sign accuracy % by diffusion step t ({args.windows} windows x each formula)")
        print(table.to_string())
    print(f"\n{time.perf_counter() - tic:.0f} s")


if __name__ == "__main__":
    main()
