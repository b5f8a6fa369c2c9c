"""The project's Mish (one exponential, closed-form derivative) against `torch.nn.Mish`, alone
and inside the laptop networks, on this CPU.

    OMP_NUM_THREADS=1 python benchmarks/mish_speed.py [--profile laptop] [--repeats 5]

Rows: the activation alone on a (256, 128, 24) tensor (forward; forward and backward), then
each laptop network with random weights (the Maze2d planner's U-Net at Large's 32 knots with
map-feature inputs, the PushT policy's U-Net at H16 and H192): a training step's forward and
backward at the profile's batch size, and a no-grad forward at a sampling batch (what a reverse
step costs). Each configuration is timed with torch's Mish and with the project's, alternately,
`--repeats` times; the table gives the median milliseconds and the speed-up.
"""
from __future__ import annotations

import argparse
import statistics
import time

import torch
from torch import nn

from ltldog.data.pusht_windows import ACTION_DIM as PUSHT_ACTION_DIM, OBS_DIM as PUSHT_OBS_DIM
from ltldog.data.windows import TRANSITION_DIM
from ltldog.experiments.configs import for_maze
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_policy import TASKS
from ltldog.models.conditional_unet import ConditionalUnet1D
from ltldog.models.helpers import Mish
from ltldog.models.map_features import N_FEATURES as N_MAP_FEATURES
from ltldog.models.temporal import TemporalUnet


def with_activation(net: nn.Module, torch_mish: bool) -> nn.Module:
    """`net` with every Mish module replaced by torch's (True) or the project's (False), in place."""
    for name, child in net.named_children():
        if isinstance(child, (Mish, nn.Mish)):
            setattr(net, name, nn.Mish() if torch_mish else Mish())
        else:
            with_activation(child, torch_mish)
    return net


def median_ms(fn, repeats: int, inner: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        tic = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - tic) / inner * 1e3)
    return statistics.median(times)


def network_cases(profile) -> dict[str, tuple[nn.Module, callable, int, int]]:
    """name -> (network, inputs(batch) -> args, training batch, sampling batch)."""
    planner = for_maze(profile.planner, "large")
    unet = TemporalUnet(transition_dim=TRANSITION_DIM, dim=planner.dim, dim_mults=tuple(planner.dim_mults),
                        extra_inputs=N_MAP_FEATURES)
    knots = planner.horizon_steps // planner.stride
    cases = {"Maze2d planner U-Net (Large, 32 knots)": (
        unet, lambda b: (torch.randn(b, knots, TRANSITION_DIM + N_MAP_FEATURES), torch.randint(0, 256, (b,))),
        for_maze(profile.planner_train, "large").batch_size, 200)}
    for name in ("h16", "h192"):
        task, policy = TASKS[name], for_maze(profile.policy, name)
        net = ConditionalUnet1D(action_dim=PUSHT_ACTION_DIM, global_cond_dim=task.n_obs_steps * PUSHT_OBS_DIM,
                                down_dims=tuple(policy.down_dims), kernel=policy.kernel, n_groups=policy.n_groups,
                                step_embed_dim=policy.step_embed_dim)
        cases[f"PushT policy U-Net ({name.upper()})"] = (
            net, lambda b, task=task: (torch.randn(b, task.horizon, PUSHT_ACTION_DIM), torch.randint(0, 100, (b,)),
                                       torch.randn(b, task.n_obs_steps * PUSHT_OBS_DIM)),
            for_maze(profile.policy_train, name).batch_size, 300 if name == "h192" else 500)
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    torch.manual_seed(0)
    rows = []
    x = torch.randn(256, 128, 24)
    for label, grad in (("forward", False), ("forward + backward", True)):
        xx = x.clone().requires_grad_(grad)
        for_act = {}
        for torch_mish in (True, False):
            act = nn.Mish() if torch_mish else Mish()
            fn = (lambda act=act: act(xx).backward(torch.ones_like(xx))) if grad else (lambda act=act: act(xx))
            for_act[torch_mish] = median_ms(fn, args.repeats, 20)
        rows.append((f"Mish alone, (256, 128, 24), {label}", for_act[True], for_act[False]))
    for name, (net, inputs, train_batch, sample_batch) in network_cases(get_profile(args.profile)).items():
        train_in, sample_in = inputs(train_batch), inputs(sample_batch)

        def train_step():
            net.zero_grad(set_to_none=True)
            net(*train_in).square().mean().backward()

        def sample_step():
            with torch.no_grad():
                net(*sample_in)

        for label, fn, batch in (("training step", train_step, train_batch), ("no-grad forward", sample_step,
                                                                              sample_batch)):
            times = {True: [], False: []}
            for _ in range(args.repeats):
                for torch_mish in (True, False):
                    with_activation(net, torch_mish)
                    times[torch_mish].append(median_ms(fn, 1, 3))
            rows.append((f"{name}, {label}, batch {batch}", statistics.median(times[True]),
                         statistics.median(times[False])))
    print(f"threads: {torch.get_num_threads()}, CPU capability: {torch.backends.cpu.get_cpu_capability()}")
    print("| case | torch.nn.Mish ms | ltldog Mish ms | speed-up |\n|---|---|---|---|")
    for name, base, ours in rows:
        print(f"| {name} | {base:.1f} | {ours:.1f} | {base / ours:.2f}x |")


if __name__ == "__main__":
    main()
