"""Choosing LTLDoG's guidance on PushT (scale, and the closed loop's replan schedule), on
starts outside the test set.

    python benchmarks/pusht_guidance.py [--method ltldog_s] [--scales 0.02 0.05 0.1 0.2]
        [--steps 5] [--starts 10] [--first-seed 200000] [--profile laptop]
        [--task h16|h192] [--every 1] [--held-out] [--replan 48:0.5 96:0.5] [--unguided]
        [--margins 0 0.5] [--value-steps 12000]

The profile's policy for `--task` (H16: the 10 avoidance formulas; H192: every `--every`-th of
the 30 training Until formulas) plans each formula from `--starts` starts drawn as the test
starts are (`initial_state(seed, "ltl")`) but from seeds `--first-seed` on, far from the
authors' test seeds 100000-100049. `--held-out` (H192) plans Table IV's 6 held-out formulas
instead; with `--first-seed 100000 --starts 50` a row is then that table's held-out column at
another setting (the same episodes and noise), for a setting already chosen on the tuning
starts. One markdown row per setting: satisfaction of the executed
agent positions (exact, the authors' reading), the score, sampling seconds and denoiser rows
per episode. `--replan PERIOD:DEPTH` adds, per scale, the closed loop with formula progression
(`pusht_replan`: a replan every PERIOD actions, warm-started at DEPTH of the diffusion steps).
LTLDoG-R's value model is the one the tables use (trained through the cache); `--margins`
(LTLDoG-R) guides each plan until its predicted value exceeds each margin (0: the paper's);
`--value-steps` trains LTLDoG-R's value model that many steps instead of the profile's (going on
from a shorter one's checkpoint in the cache).
"""
from __future__ import annotations

import argparse
import dataclasses

import numpy as np
import torch

from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_ltl import (
    OPEN_LOOP_METHODS, PushTClosedLoop, PushTGuidance, PushTSelected, avoidance_formulas, episode_trials, over_starts,
    pusht_guidance, temporal_formulas)
from ltldog.experiments.pusht_policy import ensure_policy
from ltldog.experiments.pusht_replan import PushTReplan
from ltldog.experiments.replan import EvaluationCounter


def scaled(base, scale: float, steps: int, margin: float = 0.0):
    """`base` guidance at another scale, number of repeats and (LTLDoG-R) stopping margin."""
    if isinstance(base, PushTGuidance):
        if margin:
            raise SystemExit("--margins applies to LTLDoG-R's learned guide, not to LTLDoG-S")
        return dataclasses.replace(base, scale=scale, n_guide_steps=steps)
    if isinstance(base, PushTSelected):
        return dataclasses.replace(base, guidance=scaled(base.guidance, scale, steps, margin))
    return dataclasses.replace(base, guide=dataclasses.replace(base.guide, scale=scale, n_guide_steps=steps, margin=margin))


def replan_config(text: str) -> PushTReplan:
    period, depth = text.split(":")
    return PushTReplan(period=int(period), warm_depth=float(depth))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="ltldog_s", choices=[m for m in OPEN_LOOP_METHODS if m != "diffusion_policy"])
    ap.add_argument("--scales", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.2])
    ap.add_argument("--steps", type=int, default=5, help="guide repeats per reverse step")
    ap.add_argument("--starts", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=200_000)
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--task", default="h16", choices=["h16", "h192"])
    ap.add_argument("--every", type=int, default=1, help="H192: every k-th training formula")
    ap.add_argument("--held-out", action="store_true", help="H192: the 6 held-out formulas instead")
    ap.add_argument("--replan", type=replan_config, nargs="*", default=[], metavar="PERIOD:DEPTH")
    ap.add_argument("--no-open-loop", action="store_true", help="only the --replan rows")
    ap.add_argument("--unguided", action="store_true", help="also a row for the unguided policy")
    ap.add_argument("--margins", type=float, nargs="+", default=[0.0], help="LTLDoG-R: guide until value > margin")
    ap.add_argument("--value-steps", type=int, help="LTLDoG-R: the value model's training steps (default: the profile's)")
    args = ap.parse_args()
    if args.held_out and args.task != "h192":
        ap.error("--held-out is Table IV's held-out set: it needs --task h192")
    profile = get_profile(args.profile)
    if args.value_steps:
        profile = profile.override(policy_value_train={"steps": args.value_steps})
    policy = ensure_policy(profile, args.task, progress=False)
    training = avoidance_formulas() if args.task == "h16" else temporal_formulas()[0]
    formulas = (temporal_formulas()[1] if args.held_out else training)[::args.every]
    starts = list(range(args.first_seed, args.first_seed + args.starts))
    base = pusht_guidance(args.method, profile, args.task, training)
    print(f"{args.method} on {args.task}: {len(formulas)} formulas x {len(starts)} starts from seed {args.first_seed}, "
          f"{torch.get_num_threads()} torch threads\n")
    print("| method | scale | repeats | margin | replan (period : depth) | satisfaction % (exact) | satisfaction % "
          "(authors' reading) | score | sampling s / episode | denoiser rows / episode |\n|---|---|---|---|---|---|---|---|---|---|")
    settings = [("diffusion_policy", None, None, None)] if args.unguided else []
    for scale in args.scales:
        for margin in args.margins:
            guidance = scaled(base, scale, args.steps, margin)
            settings += [] if args.no_open_loop else [(args.method, scale, margin, guidance)]
            settings += [(f"{args.method}_replan", scale, margin, PushTClosedLoop(guidance, r)) for r in args.replan]
    for name, scale, margin, guidance in settings:
        counter = EvaluationCounter(policy)
        trials = episode_trials(policy, formulas, starts, guidance=guidance)
        counter.close()
        cells = [over_starts(trials, k) for k in ("sat_exact", "sat_dtl", "score")]
        schedule = f"{guidance.replan.period} : {guidance.replan.warm_depth}" if isinstance(guidance, PushTClosedLoop) else "-"
        print(f"| {name} | {scale or '-'} | {args.steps if guidance else '-'} | {'-' if margin is None else margin} | {schedule} | "
              f"{100 * cells[0][0]:.1f} +- {100 * cells[0][1]:.1f} | {100 * cells[1][0]:.1f} | "
              f"{cells[2][0]:.3f} +- {cells[2][1]:.3f} | {np.mean(trials['seconds_sampling']):.2f} | "
              f"{counter.rows / len(trials['score']):.0f} |", flush=True)


if __name__ == "__main__":
    main()
