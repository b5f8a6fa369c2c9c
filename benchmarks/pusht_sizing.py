"""Sizing Diffusion Policy on PushT for 2 CPU cores: the test-start score against wall-clock
training time, per network size, batch and learning rate.

    python benchmarks/pusht_sizing.py TASK [--policy F=V ...] [--train F=V ...]
        [--every 2000] [--minutes 30] [--starts 50] [--sampling 100 16] [--first STEPS]
    e.g. ... h16 --policy demos='"expert"' down_dims='(32,64,128)' --train batch_size=256 lr=3e-4

The laptop profile with the named policy / policy_train fields changed trains in steps of
`--every` through the artifact cache (each length is its own cached policy, a longer one goes
on from the shorter one's checkpoint, so an interrupted study resumes; the minutes are each
length's own training time as stored with it). After each length
the EMA policy runs the authors' test starts (seeds 100000 on) closed loop (H16) or open loop
(H192); the last length is also run at each of `--sampling` reverse steps (strided DDPM).
Prints one markdown row per run (from length `--first` on) until `--minutes` of training have
been spent.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from ltldog.experiments.configs import for_maze
from ltldog.experiments.profiles import get_profile, parse_fields
from ltldog.experiments.pusht_policy import TASKS, build_policy_diffusion, ensure_policy, policy_folder, run_episodes


def row(task: str, profile, steps: int, spent: float, starts: list[int], sampling: int | None) -> str:
    policy = ensure_policy(profile, task, progress=False)
    if sampling is not None:
        policy.sampling_steps = sampling
    state = torch.load(policy_folder(profile, task)[0] / "model.pt", weights_only=True)
    tic = time.perf_counter()
    run = run_episodes(policy, starts)
    wall = time.perf_counter() - tic
    held = state["held_out_losses"][-1][1] if state["held_out_losses"] else float("nan")
    visited = sampling or policy.diffusion.n_diffusion_steps
    return (f"| {steps} | {spent / 60:.1f} | {steps * for_maze(profile.policy_train, task).batch_size:,} | "
            f"{np.mean(state['losses'][-50:]):.4f} | {held:.4f} | {visited} | "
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
    args = ap.parse_args()
    base = get_profile("laptop").override(policy=parse_fields(args.policy), policy_train=parse_fields(args.train))
    net = build_policy_diffusion(for_maze(base.policy, args.task), TASKS[args.task])
    params = sum(p.numel() for p in net.parameters())
    print(f"{args.task}: policy {parse_fields(args.policy)}, training {parse_fields(args.train)}, {params:,} parameters, "
          f"{torch.get_num_threads()} torch threads\n")
    print("| steps | training minutes (cumulative) | windows seen | last-50 loss | held-out loss | reverse steps | "
          "score (mean +- std) | success % | sampling s / episode | evaluation s |\n"
          "|---|---|---|---|---|---|---|---|---|---|")
    starts = list(range(base.evaluation.pusht_first_seed, base.evaluation.pusht_first_seed + args.starts))
    at = lambda steps: base.override(policy_train={  # noqa: E731
        "steps": {**base.policy_train.steps, args.task: steps}, "checkpoint_every": args.every,
        "eval_every": args.every})
    spent, steps = 0.0, 0
    while spent < 60 * args.minutes:
        steps += args.every
        ensure_policy(at(steps), args.task, progress=False)
        saved = torch.load(policy_folder(at(steps), args.task)[0] / "model.pt", weights_only=True)
        spent += args.every / saved["steps_per_second"]  # this length's own training time (also on a resume)
        if steps >= args.first:
            print(row(args.task, at(steps), steps, spent, starts, None), flush=True)
    for sampling in args.sampling:
        print(row(args.task, at(steps), steps, spent, starts, sampling), flush=True)


if __name__ == "__main__":
    main()
