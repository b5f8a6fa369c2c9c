"""How far LTLDoG-R's guide moves its own value on PushT: per reverse step, the value model's
mean prediction before and after the guide's passes, and the share of rows it still rates at
or below the margin (the rows it keeps moving), with the episodes' satisfaction.

    python benchmarks/pusht_value_probe.py [--task h192] [--scales 0.2 5 50] [--every 6]
        [--starts 4] [--first-seed 200000] [--value-steps N] [--method ltldog_r] [--report 25]

The profile's policy and value model (`--value-steps`: trained that many steps instead), every
`--every`-th training formula (H192; H16: the avoidance formulas) x `--starts` starts from
`--first-seed` (tuning starts, outside the test seeds), open loop for H192 and the closed loop
for H16, the guide at each of `--scales`. Prints one table per scale, a row every `--report`
reverse steps (of the first replan).
"""
from __future__ import annotations

import argparse
import dataclasses
from collections import defaultdict

import numpy as np
import torch

from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_ltl import avoidance_formulas, pusht_guidance, temporal_formulas, value_model, verdicts
from ltldog.experiments.pusht_policy import ensure_policy, run_episodes
from ltldog.experiments.pusht_value import PolicyRegressorGuide, regressor_guide


@dataclasses.dataclass
class Recorder(PolicyRegressorGuide):
    """The LTLDoG-R guide, recording its value model's predictions before and after each step's passes."""
    record: dict = dataclasses.field(default_factory=lambda: defaultdict(list))

    def predict(self, diffusion, x: torch.Tensor, t: int) -> np.ndarray:
        rows = torch.arange(x.shape[0], device=x.device)
        with torch.no_grad():
            return self.value_fn(diffusion)(x, torch.full_like(rows, t), rows).cpu().numpy()

    def before_step(self, diffusion, x_t: torch.Tensor, t: int, cond) -> torch.Tensor:
        out = super().before_step(diffusion, x_t, t, cond)
        if t >= self.settings.t_stopgrad:
            self.record[t].append((self.predict(diffusion, x_t, t), self.predict(diffusion, out, t)))
        return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="h192", choices=["h16", "h192"])
    ap.add_argument("--method", default="ltldog_r", choices=["ltldog_r", "ltldog_r_actions"])
    ap.add_argument("--scales", type=float, nargs="+", default=[0.2, 5.0, 50.0])
    ap.add_argument("--every", type=int, default=6, help="every k-th training formula")
    ap.add_argument("--starts", type=int, default=4)
    ap.add_argument("--first-seed", type=int, default=200_000)
    ap.add_argument("--value-steps", type=int, help="the value model's training steps (default: the profile's)")
    ap.add_argument("--report", type=int, default=25, help="a row every this many reverse steps")
    args = ap.parse_args()
    profile = get_profile("laptop")
    if args.value_steps:
        profile = profile.override(policy_value_train={"steps": args.value_steps})
    policy = ensure_policy(profile, args.task, progress=False)
    training = avoidance_formulas() if args.task == "h16" else temporal_formulas()[0]
    formulas = [f for f in training[::args.every] for _ in range(args.starts)]
    starts = [args.first_seed + i for _ in training[::args.every] for i in range(args.starts)]
    learned = pusht_guidance(args.method, profile, args.task, training)
    model = value_model(policy, learned, progress=False)
    print(f"{args.method} on {args.task}: {len(formulas)} episodes, value model {learned.value.train.steps} steps\n")
    for scale in args.scales:
        settings = dataclasses.replace(learned.guide, scale=scale)
        base = regressor_guide(model, formulas, settings)
        guide = Recorder(base.model, base.embedding, settings)
        run = run_episodes(policy, starts, guide=lambda k: guide)
        first = {t: calls[0] for t, calls in guide.record.items()}  # the first replan's
        sat = verdicts(run["states"], formulas)["exact"]
        print(f"scale {scale}: satisfied {100 * sat.mean():.1f}%, score {run['score'].mean():.3f}\n")
        print("| t | mean value before | rated <= margin before | mean value after | rated <= margin after |\n"
              "|---|---|---|---|---|")
        for t in sorted(first, reverse=True)[::args.report]:
            before, after = first[t]
            print(f"| {t} | {before.mean():+.3f} | {np.mean(before <= settings.margin):.2f} | {after.mean():+.3f} | "
                  f"{np.mean(after <= settings.margin):.2f} |")
        print(flush=True)


if __name__ == "__main__":
    main()
