"""Sizing Diffusion Policy on PushT for 2 CPU cores: the test-start score against wall-clock
training time, per network size, batch and learning rate.

    python benchmarks/pusht_sizing.py TASK [--policy F=V ...] [--train F=V ...]
        [--every 2000] [--minutes 30] [--starts 50] [--sampling 100 16] [--first STEPS] [--start STEPS]
        [--seeds 0 1 2] [--first-seed 200000] [--half] [--shelve]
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
`--shelve` keeps each length's EMA weights on benchmarks/state (`shipped.shelve`), and a study
with a shelved length goes on from it (a warm start: its weights, a fresh optimiser), counting
its minutes, so a training longer than one session spans several.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import torch

from ltldog.experiments import shipped
from ltldog.experiments.configs import for_maze
from ltldog.experiments.profiles import get_profile, parse_fields
from ltldog.experiments.pusht_policy import (TASKS, DiffusionPolicy, build_policy_diffusion, ensure_policy, policy_folder,
                                             run_episodes)


def half(policy: DiffusionPolicy) -> DiffusionPolicy:
    """`policy` with its weights rounded to 16 bits and back (what a shipped policy runs)."""
    with torch.no_grad():
        for p in policy.diffusion.parameters():
            p.copy_(p.half().float())
    return policy


def evaluate(policy: DiffusionPolicy, starts: list[int], seeds: list[int]) -> dict[str, np.ndarray]:
    """`run_episodes` from `starts` once per sampling seed of `seeds`, concatenated, with the wall time."""
    tic = time.perf_counter()
    runs = [run_episodes(policy, starts, seed=s) for s in seeds]
    run = {k: np.concatenate([r[k] for r in runs]) for k in ("score", "success", "seconds_sampling")}
    return {**run, "wall": time.perf_counter() - tic}


def row(policy: DiffusionPolicy, steps: int, batch_size: int, spent: float, run: dict[str, np.ndarray]) -> str:
    """One markdown row: `policy` (trained `steps` at `batch_size`) and its `evaluate` run."""
    wall = run["wall"]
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
    ap.add_argument("--shelve", action="store_true", help="keep each length's EMA weights on benchmarks/state")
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
    kept = shipped.warm_start(policy_folder(at(10**9), args.task)[1]) if args.shelve and not cooldown else None
    if kept is not None:  # a shelved length of this study: go on from it
        entry = shipped.manifest(shipped.TRAINING_STATE)[kept.name]
        steps, spent = entry["steps"], 60 * entry["checks"]["training_minutes"]
        print(f"going on from {kept} ({steps} steps, {spent / 60:.1f} min)\n")
        if spent >= 60 * args.minutes:
            sys.exit(f"the shelved run has already trained {spent / 60:.1f} min: pass a larger --minutes to go on")
    while spent < 60 * args.minutes and not (cooldown and steps == args.start):
        steps = args.start if cooldown else steps + args.every
        policy = prepare(ensure_policy(at(steps), args.task, progress=False))
        spent += (cooldown or args.every) / policy.training["steps_per_second"]  # this length's own training time (also on a resume)
        if steps < args.first and not args.shelve:
            continue
        run = evaluate(policy, starts, args.seeds)
        if args.shelve:  # the latest length, for a later session to go on from
            shipped.shelve(policy_folder(at(steps), args.task)[0] / "model.pt", shipped.TRAINING_STATE,
                           command=f"python benchmarks/pusht_sizing.py {' '.join(sys.argv[1:])}",
                           checks={"score": round(float(run["score"].mean()), 3), "starts": len(starts),
                                   "training_minutes": round(spent / 60, 2)})
        print(row(policy, steps, batch_size, spent, run), flush=True)
    for sampling in args.sampling:
        policy.sampling_steps = sampling
        print(row(policy, steps, batch_size, spent, evaluate(policy, starts, args.seeds)), flush=True)


if __name__ == "__main__":
    main()
