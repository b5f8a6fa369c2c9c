"""The shape-generalisation protocol (docs/generalisation.md) for chosen methods under a
changed profile, without the notebook: per set exact planning satisfaction and plans
crossing a wall, and the protocol's targets (held-out shapes against Diffuser's, walls,
the Table III formulas).

    python benchmarks/generalisation_variants.py [--profile laptop] [--maze umaze]
        [--methods diffuser ltldog_r ltldog_r_posterior] [--value-train F=V ...] [--value F=V ...]
        [--posterior F=V ...] [--generalisation F=V ...]

e.g. `--value-train steps=18000` trains the value models longer (the protocol's train in fp32,
`generalisation.VALUE_TRAIN`, so `bf16=0` is the default here) and `--value model_seed=1` another
training of each value model (its initial weights and batches) on the same targets;
`--generalisation "train_shapes=('until','sequence','visit_all','precedence')"` another
training mixture (the held-out sets stay those of their shapes). Value models missing from the
cache are trained first (one thread: set OMP_NUM_THREADS).
"""
from __future__ import annotations

import argparse
import time

import pandas as pd

from ltldog.experiments.generalisation import generalisation_trials
from ltldog.experiments.ltl_table import table
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.profiles import parse_fields as fields
from ltldog.experiments.run import Run


def summary(result: pd.DataFrame, methods: list[str]) -> pd.DataFrame:
    """The protocol's targets per LTLDoG-R method (as the notebook's last table)."""
    def mean(metric, method, sets):
        part = result[(result.metric == metric) & (result.method == method) & result.formulas.isin(sets)]
        return part["mean"].mean()

    names = set(result.formulas)
    held = sorted(s for s in names if s.startswith("held_out:"))
    seen = sorted(s for s in names if s.startswith("train:"))
    base = mean("planning_sat", "diffuser", held) if "diffuser" in methods else float("nan")
    return pd.DataFrame([{"method": m, "held-out shapes %": mean("planning_sat", m, held),
                          "x Diffuser's": mean("planning_sat", m, held) / max(base, 1e-9),
                          "walls held-out %": mean("wall_cross", m, held),
                          "walls training shapes %": mean("wall_cross", m, seen),
                          "Table III formulas %": mean("planning_sat", m, ["train", "test"])}
                         for m in methods if m.startswith("ltldog_r")]).round(2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--maze", default="umaze")
    ap.add_argument("--methods", nargs="+", default=["diffuser", "ltldog_r", "ltldog_r_posterior"])
    ap.add_argument("--value-train", nargs="*", default=[], help="value-model training fields, e.g. bf16=0")
    ap.add_argument("--value", nargs="*", default=[], help="value-model fields, e.g. model_seed=1")
    ap.add_argument("--posterior", nargs="*", default=[], help="LTLDoG-S fields (ltldog_r_posterior reads them)")
    ap.add_argument("--generalisation", nargs="*", default=[], help="protocol fields, e.g. train_shapes=(...)")
    args = ap.parse_args()
    profile = get_profile(args.profile).override(value_train=fields(args.value_train), value=fields(args.value),
                                                 posterior=fields(args.posterior),
                                                 generalisation=fields(args.generalisation))
    tic = time.perf_counter()
    result = table(generalisation_trials(Run(profile, progress=False), args.maze, args.methods))
    pd.set_option("display.width", 200)
    for metric in ("planning_sat", "wall_cross"):
        part = result[result.metric == metric]
        print(f"\n{metric} (%, mean over groups)")
        print(part.pivot_table(index="formulas", columns="method", values="mean")
              .reindex(columns=args.methods).round(1).to_string())
    print("\n" + summary(result, args.methods).to_string(index=False))
    print(f"\n{time.perf_counter() - tic:.0f} s")


if __name__ == "__main__":
    main()
