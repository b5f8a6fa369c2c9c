"""How long a planner configuration must train to keep to the corridors: unguided plans from 100
random starts (goal reached, wall crossed, 95% Wilson intervals) against wall-clock training time.

    python benchmarks/planner_length.py MAZE|ROOM [--planner F=V ...] [--train F=V ...]
        [--every 1000] [--minutes 30] [--starts 100] [--shelve]
    e.g. ... large --planner stride=16 --train batch_size=256 bf16=0

The laptop profile with the named planner / planner_train fields changed trains in steps of
`--every` through the artifact cache: each length is its own cached planner, and a longer one
goes on from the shorter one's checkpoint (`train.shorter_run`), so the study resumes where an
interrupted run stopped and costs one training of the longest length. Prints one markdown row
per length until `--minutes` of training have been spent (a resumed study counts its shelved
minutes, so going on needs a `--minutes` above them). `--shelve` keeps the latest length's
EMA weights on `benchmarks/state/` (`ltldog.experiments.shipped`): a fresh clone (a later
session) goes on from there instead of from step 0. With `cooldown=N` among the training
fields the study trains one length: the constant-rate run it finds (shelved, or step 0) and N
more steps at a rate falling linearly to zero.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import torch

from ltldog.experiments import maze_planning as mp
from ltldog.experiments import shipped
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.planner import ensure_planner, planner_folder, planner_identity
from ltldog.experiments.profiles import get_profile, parse_fields
from ltldog.experiments.rooms import ROOMS, room_profile


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maze")
    ap.add_argument("--planner", nargs="*", default=[])
    ap.add_argument("--train", nargs="*", default=[])
    ap.add_argument("--every", type=int, default=1000)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--starts", type=int, default=100)
    ap.add_argument("--shelve", action="store_true", help="keep each length's EMA weights on benchmarks/state")
    args = ap.parse_args()
    base = get_profile("laptop")
    if args.maze in ROOMS:  # a room's data, horizon and length (ltldog.experiments.rooms)
        base = room_profile(base, args.maze)
    base = base.override(planner=parse_fields(args.planner), planner_train=parse_fields(args.train))
    print(f"{args.maze}: planner {parse_fields(args.planner)}, training {parse_fields(args.train)}, "
          f"{torch.get_num_threads()} torch threads\n")
    print("| steps | training minutes (cumulative) | windows seen | last-50 loss | held-out loss | "
          "reach goal % [95%] | cross a wall % [95%] |\n|---|---|---|---|---|---|---|")
    ensure_dataset(base, args.maze, progress=False)  # generated once, not counted as training
    at = lambda steps: base.override(planner_train={  # noqa: E731
        "steps": {**base.planner_train.steps, args.maze: steps}, "checkpoint_every": args.every,
        "eval_every": args.every})
    spent, steps = 0.0, 0
    kept = shipped.warm_start(planner_identity(at(10**9), args.maze)) if args.shelve else None
    if kept is not None:  # a shelved length of this study: go on from it
        entry = shipped.manifest(shipped.TRAINING_STATE)[kept.name]
        steps, spent = entry["steps"], 60 * entry["checks"]["training_minutes"]
        print(f"going on from {kept} ({steps} steps, {spent / 60:.1f} min)\n")
    cooldown = parse_fields(args.train).get("cooldown", 0)
    if spent >= 60 * args.minutes:
        sys.exit(f"the shelved run has already trained {spent / 60:.1f} min, at least --minutes {args.minutes:g}: "
                 f"pass a larger --minutes to go on")
    while spent < 60 * args.minutes:
        steps += cooldown or args.every
        profile = at(steps)
        tic = time.perf_counter()
        planner = ensure_planner(profile, args.maze, progress=False)
        spent += time.perf_counter() - tic
        state = torch.load(planner_folder(profile, args.maze)[0] / "model.pt", weights_only=True)
        check = mp.plan_check(planner, args.starts)
        if args.shelve:  # the latest length, for a later session to go on from
            shipped.shelve(planner_folder(profile, args.maze)[0] / "model.pt", shipped.TRAINING_STATE,
                           command=f"python benchmarks/planner_length.py {' '.join(sys.argv[1:])}",
                           checks={**check, "training_minutes": round(spent / 60, 2)})
        held = state["held_out_losses"][-1][1] if state["held_out_losses"] else float("nan")
        r, c = check["reach_ci"], check["cross_ci"]
        print(f"| {steps} | {spent / 60:.1f} | {steps * profile.planner_train.batch_size:,} | "
              f"{np.mean(state['losses'][-50:]):.4f} | {held:.4f} | {check['reach']:.0f} [{r[0]:.0f}, {r[1]:.0f}] | "
              f"{check['cross']:.0f} [{c[0]:.0f}, {c[1]:.0f}] |", flush=True)
        if cooldown:
            break


if __name__ == "__main__":
    main()
