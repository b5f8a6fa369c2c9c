"""Training speed of a Maze2d value model (LTLDoG-R) in bf16 autocast against fp32 on this CPU.

    OMP_NUM_THREADS=1 python benchmarks/value_precision.py [--profile laptop] [--maze umaze] [--steps 20]

The profile's value model for the maze's Table III training formulas, one training step
(forward, backward, Adam) on a batch of random noisy windows at the profile's batch size,
timed over `--steps` steps after two warm-up steps, each precision twice in turn. Prints
steps per second, and whether the CPU has bf16 instructions (`train.cpu_has_bf16`).
"""
from __future__ import annotations

import argparse
import time

import torch

from ltldog.data.windows import endpoint_conditions
from ltldog.envs import maze2d
from ltldog.experiments.ltl_table import ltl_task
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.train import cpu_has_bf16
from ltldog.experiments.value_model import build_value_model, value_model_spec
from ltldog.ltl.graph import vocabulary


def steps_per_second(model, batch, bf16: bool, steps: int) -> float:
    opt = torch.optim.Adam(model.parameters(), lr=1e-4)
    gen = torch.Generator().manual_seed(0)

    def step():
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            loss = model.loss(batch, gen)
        loss.backward()
        opt.step()
        opt.zero_grad(set_to_none=True)

    for _ in range(2):
        step()
    tic = time.perf_counter()
    for _ in range(steps):
        step()
    return steps / (time.perf_counter() - tic)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--maze", default="umaze")
    ap.add_argument("--steps", type=int, default=20)
    args = ap.parse_args()
    profile = get_profile(args.profile)
    maze = maze2d.make(args.maze)
    spec = value_model_spec(profile, ltl_task(profile, maze))
    model = build_value_model(spec, len(vocabulary(list(maze.regions))))
    size, formulas = spec.train.batch_size, spec.targets.formulas
    torch.manual_seed(0)
    x0 = torch.rand(size, spec.targets.knots, 6) * 2 - 1
    batch = (x0, endpoint_conditions(x0), model.graphs(formulas, list(maze.regions)),
             torch.randint(len(formulas), (size,)), torch.randn(size))
    print(f"{args.profile} {args.maze} value model, batch {size}, {spec.targets.knots} knots, "
          f"{sum(p.numel() for p in model.parameters()):,} parameters, {torch.get_num_threads()} thread(s), "
          f"bf16 instructions: {cpu_has_bf16()}")
    for bf16 in (True, False, True, False):
        print(f"  {'bf16 autocast' if bf16 else 'fp32'}: {steps_per_second(model, batch, bf16, args.steps):.2f} steps/s")


if __name__ == "__main__":
    main()
