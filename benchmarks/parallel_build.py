"""Training throughput on this CPU: one process with N threads against N one-thread processes.

    python benchmarks/parallel_build.py [--workers 2] [--steps 300] [--mazes umaze large]

Each process runs the planner's training step (the profile's batch and precision, random
windows: `bench_planner.train_rate`). Run on an idle machine; prints a markdown table.
"""
from __future__ import annotations

import argparse
import os
import sys
from multiprocessing import get_context

sys.path.insert(0, os.path.dirname(__file__))


def _rate(threads: int, profile: str, maze: str, steps: int, out) -> None:
    import torch

    torch.set_num_threads(threads)
    from bench_planner import train_rate
    from ltldog.experiments.profiles import get_profile

    out.put(train_rate(get_profile(profile), maze, steps))


def side_by_side(target, args: tuple, n_procs: int) -> list:
    """Run `target(*args, queue)` in `n_procs` spawned processes at once; what each put."""
    ctx = get_context("spawn")
    out = ctx.Queue()
    procs = [ctx.Process(target=target, args=(*args, out)) for _ in range(n_procs)]
    for p in procs:
        p.start()
    results = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return results


def run(n_procs: int, threads: int, profile: str, maze: str, steps: int) -> list[float]:
    return side_by_side(_rate, (threads, profile, maze, steps), n_procs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--mazes", nargs="*", default=["umaze", "large"])
    args = ap.parse_args()
    n = args.workers
    print(f"| maze | 1 process x 1 thread | 1 process x {n} threads | {n} processes x 1 thread (sum) | "
          f"threads speed-up | processes speed-up |")
    print("|---|---|---|---|---|---|")
    for maze in args.mazes:
        one = run(1, 1, args.profile, maze, args.steps)[0]
        threaded = run(1, n, args.profile, maze, args.steps)[0]
        parallel = sum(run(n, 1, args.profile, maze, args.steps))
        print(f"| {maze} | {one:.2f} steps/s | {threaded:.2f} | {parallel:.2f} | "
              f"{threaded / one:.2f}x | {parallel / one:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
