"""Planner training throughput on this CPU: training windows per second by knots (stride),
batch size, U-Net width and precision, at the laptop profile's Medium and Large horizons.

    python benchmarks/planner_throughput.py [--mazes medium large] [--steps 8] [--threads 2]

Each row times `--steps` optimiser steps (after 2 warm-up steps) of the laptop planner with
the named fields changed (`bench_planner.train_rate`: random windows, the profile's loss, one
process at `--threads` threads). Windows/s = batch x steps/s, the rate at which the planner
sees training data; the study of what it learns per wall-clock second is the length study.
Run on an idle machine; prints a markdown table.
"""
from __future__ import annotations

import argparse
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(__file__))

from bench_planner import train_rate  # noqa: E402
from ltldog.experiments.profiles import get_profile  # noqa: E402

VARIANTS = [  # (label, planner fields, planner_train fields)
    ("stride 4 (the profile)", {}, {}),
    ("stride 4, fp32", {}, {"bf16": False}),
    ("stride 8", {"stride": 8}, {}),
    ("stride 8, fp32", {"stride": 8}, {"bf16": False}),
    ("stride 16", {"stride": 16}, {}),
    ("stride 16, fp32", {"stride": 16}, {"bf16": False}),
    ("stride 8, batch 256, fp32", {"stride": 8}, {"bf16": False, "batch_size": 256}),
    ("stride 16, batch 256, fp32", {"stride": 16}, {"bf16": False, "batch_size": 256}),
    ("stride 8, mults (1, 4, 8), fp32", {"stride": 8, "dim_mults": (1, 4, 8)}, {"bf16": False}),
    ("stride 8, dim 64, fp32", {"stride": 8, "dim": 64}, {"bf16": False}),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mazes", nargs="*", default=["medium", "large"])
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    laptop = get_profile("laptop")
    print(f"{args.threads} torch threads, {args.steps} timed steps per row\n")
    print("| maze | variant | knots | batch | bf16 | steps/s | windows/s |\n|---|---|---|---|---|---|---|")
    for maze in args.mazes:
        for label, planner, train in VARIANTS:
            profile = laptop.override(planner=planner, planner_train=train)
            batch, bf16 = profile.planner_train.batch_size, profile.planner_train.bf16
            rate = train_rate(profile, maze, args.steps)
            print(f"| {maze} | {label} | {profile.knots(maze)} | {batch} | {bf16} | {rate:.2f} | {rate * batch:.0f} |",
                  flush=True)


if __name__ == "__main__":
    main()
