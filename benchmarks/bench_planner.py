"""Time the Diffuser planner: training steps/s and reverse-sampling plans/s per profile and maze.

    python benchmarks/bench_planner.py [--profiles laptop paper] [--batch 500] [--device cuda] [--single]

Training: `--train-steps` optimiser steps at the profile's batch size and precision.
Sampling: one full reverse pass of the profile (its sampling steps) for a batch of `--batch`
plans, unguided and with LTLDoG-S in its worst case (no element satisfied early, so every
step pays the gradient and all `n_guide_steps` checks); random weights, so the cost is
that of the network, not of a trained model's early stops. `--single` also times batch 1
(the authors sample one plan at a time) and prints the per-plan speed-up of the batch.
Prints a markdown table.
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import torch

from ltldog.experiments.configs import for_maze
from ltldog.experiments.planner import build_diffusion
from ltldog.experiments.profiles import get_profile
from ltldog.guidance import PosteriorGuide, sample, timesteps


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def train_rate(profile, maze: str, n: int, device: str = "cpu") -> float:
    config = profile.planner_for(maze)
    tc = for_maze(profile.planner_train, maze)
    d = build_diffusion(config).to(device)
    opt = torch.optim.Adam(d.parameters(), lr=tc.lr)
    x0 = torch.rand(tc.batch_size, config.knots, 6, device=device) * 2 - 1
    cond = {0: x0[:, 0, 2:], config.knots - 1: x0[:, -1, 2:]}
    for i in range(n + 2):
        if i == 2:
            _sync(device)
            start = time.perf_counter()
        for _ in range(tc.grad_accum):
            with torch.autocast(device.split(":")[0], dtype=torch.bfloat16, enabled=tc.bf16):
                loss = d.loss(x0, cond)
            loss.backward()
        opt.step()
        opt.zero_grad()
    _sync(device)
    return n / (time.perf_counter() - start)


def sample_seconds(profile, maze: str, batch: int, guided: bool, reverse_steps: int,
                   device: str = "cpu") -> float:
    """Seconds for a full reverse pass, extrapolated from `reverse_steps` timed steps."""
    config = profile.planner_for(maze)
    d = build_diffusion(config).to(device).eval()
    cond = {0: torch.zeros(batch, 4, device=device), config.knots - 1: torch.zeros(batch, 4, device=device)}
    never = lambda x0, rows: x0[:, :, 2].mean(1) - 10.0  # noqa: E731 (never positive: worst case)
    guide = PosteriorGuide(never, scale=1e-3, t_stopgrad=0) if guided else None
    sample(d, cond, guide, sampling_steps=1)  # warm-up (CUDA kernels, allocator)
    _sync(device)
    start = time.perf_counter()
    sample(d, cond, guide, sampling_steps=reverse_steps)  # a few evenly spaced steps, same cost each
    _sync(device)
    per_step = (time.perf_counter() - start) / reverse_steps
    return per_step * len(timesteps(d.n_diffusion_steps, profile.sampling.sampling_steps))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profiles", nargs="*", default=["laptop", "paper"])
    ap.add_argument("--mazes", nargs="*", default=["umaze", "medium", "large"])
    ap.add_argument("--batch", type=int, default=500)
    ap.add_argument("--train-steps", type=int, default=5)
    ap.add_argument("--reverse-steps", type=int, default=3)
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    ap.add_argument("--single", action="store_true", help="also time batch 1 (one plan at a time)")
    args = ap.parse_args()
    where = torch.cuda.get_device_name(args.device) if args.device.startswith("cuda") else platform.machine()
    print(f"device: {args.device} ({where}), {torch.get_num_threads()} torch threads, torch {torch.__version__}")
    print()
    extra = " | unguided plans/s, batch 1 | batched speed-up per plan |" if args.single else " |"
    print("| profile | maze | knots | params | train batch | bf16 | train steps/s | reverse steps "
          f"| unguided plans/s (batch {args.batch}) | LTLDoG-S worst-case plans/s" + extra)
    print("|" + "---|" * (12 if args.single else 10))
    for name in args.profiles:
        p = get_profile(name)
        for maze in args.mazes:
            config = p.planner_for(maze)
            tc = for_maze(p.planner_train, maze)
            params = sum(x.numel() for x in build_diffusion(config).parameters())
            rate = train_rate(p, maze, args.train_steps, args.device)
            n_rev = len(timesteps(config.n_diffusion_steps, p.sampling.sampling_steps))
            plain = sample_seconds(p, maze, args.batch, False, args.reverse_steps, args.device)
            guided = sample_seconds(p, maze, args.batch, True, args.reverse_steps, args.device)
            row = (f"| {name} | {maze} | {config.knots} | {params / 1e6:.2f}M | "
                   f"{tc.batch_size}x{tc.grad_accum} | {tc.bf16} | {rate:.2f} | {n_rev} | "
                   f"{args.batch / plain:.1f} | {args.batch / guided:.2f} |")
            if args.single:
                one = sample_seconds(p, maze, 1, False, args.reverse_steps, args.device)
                row += f" {1 / one:.2f} | {one * args.batch / plain:.1f}x |"
            print(row, flush=True)


if __name__ == "__main__":
    np.random.seed(0)
    main()
