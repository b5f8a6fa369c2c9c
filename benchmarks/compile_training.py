"""Training with and without `torch.compile`: the real training loop (`train`) on the real
windows of each maze's cached laptop dataset, the planner's loss, in a scratch checkpoint.

    python benchmarks/compile_training.py [--steps 200] [--mazes umaze medium large] [--threads 2]
                                          [--processes 1]

Prints one markdown row per (maze, compile): the first step's seconds (compiling, when on)
and the steps/s after it. `--processes 2 --threads 1` runs two such trainings side by side
(as `ltldog.experiments.build` does) and sums their rates. Run on an idle machine.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, os.path.dirname(__file__))
from parallel_build import side_by_side  # noqa: E402


def _one(maze: str, steps: int, compile: bool, threads: int, out) -> None:
    import torch

    torch.set_num_threads(threads)
    from ltldog.data.windows import WindowDataset
    from ltldog.envs import maze2d
    from ltldog.experiments.artifacts import ensure_dataset
    from ltldog.experiments.configs import for_maze
    from ltldog.experiments.planner import build_diffusion
    from ltldog.experiments.profiles import get_profile
    from ltldog.experiments.train import diffusion_loss, train, window_batches

    profile = get_profile("laptop")
    planner = profile.planner_for(maze)
    windows = WindowDataset(ensure_dataset(profile, maze, 0, progress=False), maze2d.make(maze), planner.knots,
                            planner.stride)
    config = type(profile.planner_train)(**{**vars(for_maze(profile.planner_train, maze)), "steps": steps})
    with tempfile.TemporaryDirectory() as tmp:
        state = train(build_diffusion(planner), window_batches(windows, windows.split()[0]), diffusion_loss, config,
                      Path(tmp) / "train.pt", seed=0, progress=False, compile=compile)
    out.put((state["first_step_seconds"], state["warm_steps_per_second"]))


def run(maze: str, steps: int, compile: bool, threads: int, processes: int) -> tuple[float, float]:
    """(longest first step in seconds, summed steps/s after it) of `processes` side by side."""
    results = side_by_side(_one, (maze, steps, compile, threads), processes)
    return max(r[0] for r in results), sum(r[1] for r in results)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--mazes", nargs="*", default=["umaze", "medium", "large"])
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--processes", type=int, default=1)
    args = ap.parse_args()
    print(f"{args.processes} process(es) x {args.threads} thread(s), {args.steps} steps, {sys.platform}")
    print("| maze | compile | first step (s) | steps/s after it | speed-up |")
    print("|---|---|---|---|---|")
    for maze in args.mazes:
        eager = run(maze, args.steps, False, args.threads, args.processes)
        compiled = run(maze, args.steps, True, args.threads, args.processes)
        for name, (first, rate) in (("no", eager), ("yes", compiled)):
            print(f"| {maze} | {name} | {first:.1f} | {rate:.2f} | {rate / eager[1]:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
