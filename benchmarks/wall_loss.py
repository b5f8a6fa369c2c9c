"""Does a wall penalty in the training loss (`ltldog.experiments.wall_penalty`) take the shipped
Medium / Large planners' unguided plans out of the walls? Fine-tunes the laptop planner from
its shipped EMA weights (a fresh Adam, the rate falling linearly to zero) with each penalty
weight (0: the same fine-tune without it, the control), then checks 100 random starts.

    python benchmarks/wall_loss.py MAZE [--weights 0 10] [--steps 2000] [--starts 100]

Each run is checkpointed under the artifact cache (`scratch/wall_loss/`), so an interrupted
one resumes. Prints one markdown row per weight.
"""
from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch

from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments import maze_planning as mp
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.configs import for_maze
from ltldog.experiments.planner import build_diffusion, ensure_planner, planner_folder
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.train import diffusion_loss, train, window_batches
from ltldog.models.loading import load_weights
from ltldog.experiments.wall_penalty import WallPenalty
from ltldog.paths import artifacts


def fine_tune(maze_name: str, weight: float, steps: int) -> tuple[dict, float]:
    """(final training state, minutes) of the shipped laptop planner fine-tuned `steps` steps."""
    base = get_profile("laptop")
    folder, identity = planner_folder(base, maze_name)
    ensure_planner(base, maze_name, progress=False)  # restores the shipped weights
    shipped = torch.load(folder / "model.pt", weights_only=True)
    config, tc = for_maze(base.planner, maze_name), for_maze(base.planner_train, maze_name)
    maze = maze2d.make(maze_name)
    dataset = WindowDataset(ensure_dataset(base, maze_name, progress=False), maze, config.knots, config.stride)
    if dataset.normalizer.state_dict() != shipped["normalizer"]:
        raise RuntimeError(f"the {maze_name} data's normaliser is not the shipped planner's")
    train_index, held_out = dataset.split()
    diffusion = build_diffusion(config, maze, dataset.normalizer)
    position = dataset.normalizer["position"]
    penalty = WallPenalty(maze, dataset.normalizer.fields["position"], position.low, position.high,
                          diffusion.alphas_cumprod, weight)
    loss_fn = (lambda model, batch, gen: model.loss(*batch, generator=gen, penalty=penalty)) if weight else diffusion_loss
    cfg = dataclasses.replace(tc, steps=steps, cooldown=steps, warmup=0)
    multiple = 2 ** (len(config.dim_mults) - 1)
    checkpoint = artifacts() / "scratch" / "wall_loss" / f"{folder.name}-w{weight:g}-{steps}.pt"
    checkpoint.parent.mkdir(parents=True, exist_ok=True)
    tic = time.perf_counter()
    state = train(diffusion, window_batches(dataset, train_index, config.goal_knots, multiple), loss_fn, cfg,
                  checkpoint, seed=1, meta={"from": identity, "wall_weight": weight}, progress=False,
                  held_out=window_batches(dataset, held_out, config.goal_knots, multiple),
                  warm_from=({k: v.float() for k, v in shipped["ema"].items()}, 0))
    return state, (time.perf_counter() - tic) / 60


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maze")
    ap.add_argument("--weights", nargs="+", type=float, default=[0.0, 10.0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--starts", type=int, default=100)
    args = ap.parse_args()
    print(f"{args.maze}: the shipped laptop planner fine-tuned {args.steps} steps, {torch.get_num_threads()} threads\n")
    print("| wall weight | training min | last-50 loss | held-out loss | reach goal % [95%] | cross a wall % [95%] | "
          "deeper than 0.1 % |\n|---|---|---|---|---|---|---|")
    for weight in args.weights:
        state, minutes = fine_tune(args.maze, weight, args.steps)
        planner = ensure_planner(get_profile("laptop"), args.maze, progress=False)
        load_weights(planner.diffusion, state["ema"])
        check = mp.plan_check(planner, args.starts)
        plans = planner.plan(mp.random_starts(planner.maze, args.starts, seed=1), seed=0)
        deep = 100 * (mp.wall_depth(planner.maze, plans) > 0.1).mean()
        r, c = check["reach_ci"], check["cross_ci"]
        print(f"| {weight:g} | {minutes:.1f} | {np.mean(state['losses'][-50:]):.4f} | {state['held_out_losses'][-1][1]:.4f} | "
              f"{check['reach']:.0f} [{r[0]:.0f}, {r[1]:.0f}] | {check['cross']:.0f} [{c[0]:.0f}, {c[1]:.0f}] | "
              f"{deep:.0f} |", flush=True)


if __name__ == "__main__":
    main()
