"""Choosing LTLDoG's guidance scale on PushT, on starts outside the test set.

    python benchmarks/pusht_guidance.py [--method ltldog_s] [--scales 0.02 0.05 0.1 0.2]
        [--steps 5] [--starts 10] [--first-seed 200000] [--profile laptop]

The laptop profile's H16 policy plans every avoidance formula from `--starts` starts drawn
as the test starts are (`initial_state(seed, "ltl")`) but from seeds `--first-seed` on, far
from the authors' test seeds 100000-100049; one markdown row per scale: satisfaction of the
executed agent positions (exact, the authors' reading), the score, and the sampling seconds
per episode. LTLDoG-R's value model is the one Table II uses (trained through the cache).
"""
from __future__ import annotations

import argparse
import dataclasses

import numpy as np
import torch

from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_ltl import (
    PushTGuidance, PushTLearned, avoidance_formulas, episode_trials, over_starts, pusht_guidance)
from ltldog.experiments.pusht_policy import ensure_policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="ltldog_s", choices=["ltldog_s", "ltldog_s_authors", "ltldog_r", "ltldog_r_actions"])
    ap.add_argument("--scales", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.2])
    ap.add_argument("--steps", type=int, default=5, help="guide repeats per reverse step")
    ap.add_argument("--starts", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=200_000)
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--unguided", action="store_true", help="also a row for the unguided policy")
    args = ap.parse_args()
    profile = get_profile(args.profile)
    policy = ensure_policy(profile, "h16", progress=False)
    formulas = avoidance_formulas()
    starts = list(range(args.first_seed, args.first_seed + args.starts))
    base = pusht_guidance(args.method, profile, "h16", formulas)
    print(f"{args.method} on {len(formulas)} avoidance formulas x {len(starts)} starts from seed {args.first_seed}, "
          f"{torch.get_num_threads()} torch threads\n")
    print("| method | scale | repeats | satisfaction % (exact) | satisfaction % (authors' reading) | score | "
          "sampling s / episode |\n|---|---|---|---|---|---|---|")
    settings = [(None, None)] if args.unguided else []
    for scale in args.scales:
        if isinstance(base, PushTGuidance):
            settings.append((scale, dataclasses.replace(base, scale=scale, n_guide_steps=args.steps)))
        else:
            settings.append((scale, PushTLearned(base.value, dataclasses.replace(base.guide, scale=scale,
                                                                               n_guide_steps=args.steps))))
    for scale, guidance in settings:
        trials = episode_trials(policy, formulas, starts, guidance=guidance)
        cells = [over_starts(trials, k) for k in ("sat_exact", "sat_dtl", "score")]
        print(f"| {args.method if guidance else 'diffusion_policy'} | {scale if scale else '-'} | "
              f"{args.steps if guidance else '-'} | {100 * cells[0][0]:.1f} +- {100 * cells[0][1]:.1f} | "
              f"{100 * cells[1][0]:.1f} | {cells[2][0]:.3f} +- {cells[2][1]:.3f} | "
              f"{np.mean(trials['seconds_sampling']):.2f} |", flush=True)


if __name__ == "__main__":
    main()
