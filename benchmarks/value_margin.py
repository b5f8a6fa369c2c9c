"""How far can LTLDoG-R's PushT value model be trusted when it says "satisfied"? On held-out
demonstration windows of H192, for each training (or held-out) Until formula: the share of
windows whose target (the formula value the model regresses) is positive, and for each margin
m the share the model predicts above m and how many of those are truly positive (precision).

    python benchmarks/value_margin.py [--windows 256] [--steps 0 100] [--margins 0 0.1 0.2 0.3 0.5]

A guide that stops once the prediction is positive (the paper's rule) stops where the model is
right about 7 times in 10; the margin of `ltldog_r_margin` is where that rises (docs/pusht-ltl.md).
The value models are the tables' (trained through the cache).
"""
from __future__ import annotations

import argparse

import numpy as np
import torch

from ltldog.data.pusht import load_demos
from ltldog.data.pusht_windows import PolicyWindows
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_ltl import pusht_guidance, temporal_formulas
from ltldog.experiments.pusht_policy import TASKS
from ltldog.experiments.pusht_value import ensure_pusht_value, window_targets
from ltldog.experiments.value_model import window_subset


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=256)
    ap.add_argument("--steps", type=int, nargs="+", default=[0, 100], help="diffusion steps the model reads at")
    ap.add_argument("--margins", type=float, nargs="+", default=[0, 0.1, 0.2, 0.3, 0.5])
    ap.add_argument("--methods", nargs="+", default=["ltldog_r", "ltldog_r_actions"])
    ap.add_argument("--profile", default="laptop")
    args = ap.parse_args()
    profile, (train, held_out) = get_profile(args.profile), temporal_formulas()
    task = TASKS["h192"]
    print("| model | formulas | t | targets > 0 % | " + " | ".join(f"> {m}: share / precision" for m in args.margins)
          + " |\n|---|---|---|---|" + "---|" * len(args.margins))
    for method in args.methods:
        spec = pusht_guidance(method, profile, "h192", train).value
        model = ensure_pusht_value(spec, progress=False)
        windows = PolicyWindows(load_demos(spec.demos or None), task.horizon, task.n_obs_steps, task.n_action_steps)
        index = window_subset(windows.split()[1], args.windows)
        actions, condition = windows.batch(index)
        for name, formulas in (("training", train), ("held out", held_out)):
            targets = window_targets(windows, formulas, index, spec.recipe, of=spec.targets_of)
            with torch.no_grad():
                embedding = model.net.formula(model.graphs(list(formulas)))
                for t in args.steps:
                    steps = torch.full((len(index),), t)
                    predicted = np.stack([model.net(actions, steps, condition, embedding[k].expand(len(index), -1)).numpy()
                                          for k in range(len(formulas))], axis=1)
                    cells = [f"{100 * (predicted > m).mean():.1f} / "
                             f"{(targets[predicted > m] > 0).mean() if (predicted > m).any() else float('nan'):.2f}"
                             for m in args.margins]
                    print(f"| {method} | {name} | {t} | {100 * (targets > 0).mean():.1f} | " + " | ".join(cells) + " |",
                          flush=True)


if __name__ == "__main__":
    main()
