"""Does the reverse process, not the network, make plans cross walls? One trained planner,
unguided plans from 100 random starts, sampled with several numbers of reverse steps and
DDIM etas (reach goal / cross a wall, 95% Wilson intervals, seconds).

    python benchmarks/planner_sampling.py MAZE STEPS [--planner F=V ...] [--train F=V ...]
    e.g. ... large 2000 --planner stride=16 --train batch_size=256 bf16=0 checkpoint_every=2000 eval_every=2000

The planner is the laptop profile's with the named fields changed and `STEPS` training steps,
taken from the artifact cache (trained if missing, e.g. by benchmarks/planner_length.py).
"""
from __future__ import annotations

import argparse
import dataclasses
import time

from ltldog.experiments import maze_planning as mp
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.profiles import parse_fields as fields

VARIANTS = {"64 steps, eta 1 (the profile)": (64, 1.0), "256 steps, eta 1 (DDPM)": (None, 1.0),
            "64 steps, eta 0 (DDIM)": (64, 0.0), "256 steps, eta 0": (None, 0.0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maze")
    ap.add_argument("steps", type=int)
    ap.add_argument("--planner", nargs="*", default=[])
    ap.add_argument("--train", nargs="*", default=[])
    ap.add_argument("--starts", type=int, default=100)
    args = ap.parse_args()
    base = get_profile("laptop")
    train = {**fields(args.train), "steps": {**base.planner_train.steps, args.maze: args.steps}}
    profile = base.override(planner=fields(args.planner), planner_train=train)
    planner = ensure_planner(profile, args.maze, progress=False)
    print(f"{args.maze}, {args.steps} steps, planner {fields(args.planner)}, training {fields(args.train)}\n")
    print("| sampling | reach goal % [95%] | cross a wall % [95%] | seconds |\n|---|---|---|---|")
    for label, (steps, eta) in VARIANTS.items():
        planner.sampling = dataclasses.replace(planner.sampling, sampling_steps=steps, eta=eta)
        tic = time.perf_counter()
        check = mp.plan_check(planner, args.starts)
        r, c = check["reach_ci"], check["cross_ci"]
        print(f"| {label} | {check['reach']:.0f} [{r[0]:.0f}, {r[1]:.0f}] | {check['cross']:.0f} [{c[0]:.0f}, "
              f"{c[1]:.0f}] | {time.perf_counter() - tic:.0f} |", flush=True)


if __name__ == "__main__":
    main()
