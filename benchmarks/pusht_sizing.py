"""Sizing Diffusion Policy on PushT for 2 CPU cores: the test-start score against wall-clock
training time, per network size, batch and learning rate.

    python benchmarks/pusht_sizing.py TASK [--policy F=V ...] [--train F=V ...]
        [--every 2000] [--minutes 30] [--starts 50] [--sampling 100 16] [--first STEPS] [--start STEPS]
        [--seeds 0 1 2] [--first-seed 200000] [--half]
    e.g. ... h16 --policy demos='"expert"' down_dims='(32,64,128)' --train batch_size=256 lr=3e-4

The laptop profile with the named policy / policy_train fields changed trains in steps of
`--every` through the artifact cache (each length is its own cached policy, a longer one goes
on from the shorter one's checkpoint, so an interrupted study resumes; the minutes are each
length's own training time as stored with it). After each length
the EMA policy runs the authors' test starts (seeds 100000 on) closed loop (H16) or open loop
(H192); the last length is also run at each of `--sampling` reverse steps (strided DDPM).
Prints one markdown row per run (from length `--first` on) until `--minutes` of training have
been spent. With `cooldown=N` among the training fields it trains one length, `--start`: the
constant-rate run of `--start - N` steps (cached, shelved or shipped: `shipped.warm_weights`)
and N more at a rate falling linearly to zero. `--seeds` runs each length once per sampling
seed (the score and success columns are over all of their episodes), `--first-seed` takes the
starts from another seed than the test starts' (200000: the tuning starts, on which the
profile's lengths are picked), `--half` rounds the EMA weights to 16 bits first (as shipped).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from ltldog.experiments.configs import for_maze
from ltldog.experiments.profiles import get_profile, parse_fields
from ltldog.experiments.pusht_policy import TASKS, DiffusionPolicy, build_policy_diffusion, ensure_policy, run_episodes


def half(policy: DiffusionPolicy) -> DiffusionPolicy:
    """`policy` with its weights rounded to 16 bits and back (what a shipped policy runs)."""
    with torch.no_grad():
        for p in policy.diffusion.parameters():
            p.copy_(p.half().float())
    return policy


def row(policy: DiffusionPolicy, steps: int, batch_size: int, spent: float, starts: list[int],
        seeds: list[int]) -> str:
    """One markdown row: `policy` (trained `steps` at `batch_size`) run from `starts` once per
    sampling seed of `seeds`."""
    tic = time.perf_counter()
    runs = [run_episodes(policy, starts, seed=s) for s in seeds]
    run = {k: np.concatenate([r[k] for r in runs]) for k in ("score", "success", "seconds_sampling")}
    wall = time.perf_counter() - tic
    held = policy.training["held_out_losses"]
    visited = policy.sampling_steps or policy.diffusion.n_diffusion_steps
    return (f"| {steps} | {spent / 60:.1f} | {steps * batch_size:,} | "
            f"{np.mean(policy.training['losses'][-50:]):.4f} | {held[-1][1] if held else float('nan'):.4f} | {visited} | "
            f"{run['score'].mean():.3f} +- {run['score'].std():.3f} | {100 * run['success'].mean():.0f} | "
            f"{run['seconds_sampling'][0]:.2f} | {wall:.0f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task", choices=["h16", "h192"])
    ap.add_argument("--policy", nargs="*", default=[])
    ap.add_argument("--train", nargs="*", default=[])
    ap.add_argument("--every", type=int, default=2000)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--starts", type=int, default=50)
    ap.add_argument("--sampling", type=int, nargs="*", default=[], help="reverse steps tried on the last length")
    ap.add_argument("--first", type=int, default=0, help="print rows from this length on (shorter ones: cached)")
    ap.add_argument("--start", type=int, default=0,
                    help="first length trained (it goes on from the longest shorter cached run, e.g. the profile's)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="sampling seeds each length runs with")
    ap.add_argument("--first-seed", type=int, help="the starts' first seed (default: the test starts')")
    ap.add_argument("--half", action="store_true", help="round the EMA weights to 16 bits, as shipped")
    args = ap.parse_args()
    policy_fields, train_fields = parse_fields(args.policy), parse_fields(args.train)
    base = get_profile("laptop").override(policy=policy_fields, policy_train=train_fields)
    net = build_policy_diffusion(for_maze(base.policy, args.task), TASKS[args.task])
    params = sum(p.numel() for p in net.parameters())
    batch_size = for_maze(base.policy_train, args.task).batch_size
    print(f"{args.task}: policy {policy_fields}, training {train_fields}, {params:,} parameters, "
          f"{torch.get_num_threads()} torch threads\n")
    print("| steps | training minutes (cumulative) | windows seen | last-50 loss | held-out loss | reverse steps | "
          "score (mean +- std) | success % | sampling s / episode | evaluation s |\n"
          "|---|---|---|---|---|---|---|---|---|---|")
    starts = (base.evaluation.pusht_seeds(args.starts) if args.first_seed is None
              else list(range(args.first_seed, args.first_seed + args.starts)))
    prepare = half if args.half else (lambda policy: policy)
    at = lambda steps: base.override(policy_train={  # noqa: E731 (checkpoints every length unless --train says)
        "steps": {**base.policy_train.steps, args.task: steps},
        **{k: train_fields.get(k, args.every) for k in ("checkpoint_every", "eval_every")}})
    cooldown = for_maze(base.policy_train, args.task).cooldown
    if cooldown and args.start <= cooldown:
        raise SystemExit(f"a cool-down of {cooldown} steps trains one length: give it with --start (> {cooldown})")
    spent, steps = 0.0, max(0, args.start - args.every)
    while spent < 60 * args.minutes and not (cooldown and steps == args.start):
        steps = args.start if cooldown else steps + args.every
        policy = prepare(ensure_policy(at(steps), args.task, progress=False))
        spent += (cooldown or args.every) / policy.training["steps_per_second"]  # this length's own training time (also on a resume)
        if steps >= args.first:
            print(row(policy, steps, batch_size, spent, starts, args.seeds), flush=True)
    for sampling in args.sampling:
        policy.sampling_steps = sampling
        print(row(policy, steps, batch_size, spent, starts, args.seeds), flush=True)


if __name__ == "__main__":
    main()
