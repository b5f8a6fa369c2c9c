"""Where the H192 policy's score is lost: the demonstrations' own open-loop fragility, and the
laptop H192 policy replanning more often than once.

    python benchmarks/pusht_open_loop.py replay [--episodes 100] [--sigmas 0 1 2 5 10] [--strides 2 4 8] (also moving-average widths) [--max-reach PX]
    python benchmarks/pusht_open_loop.py replan [--executed 191 48 16 8] [--starts 50] [--h16]

`replay`: the first `--episodes` demonstrations of the H192 policy's set, each replayed open loop
from its first state in the batch world with its recorded actions perturbed: i.i.d. Gaussian
noise of `sigma` px per step, or one constant offset of `sigma` px in a random direction (a plan
shifted as a whole). The score is the authors' (the highest reward over the episode's 191 steps
or its own length, whichever is longer). It bounds what an open-loop plan can score when it is
as far off the demonstrations as sigma. With `--max-reach PX` the demonstrations are instead solved
afresh from the same seeds (0, 1, ...) by the expert with its targets limited to PX from the agent
(the shipped sets' expert: 40 px, about 16 px of motion a step), to see whether a slower expert's
pushes survive open-loop errors better.

`replan`: the shipped laptop H192 policy (192 planned actions, 2 observations) executing
`executed` actions per plan and replanning (191 = one open-loop plan, the Table IV protocol) on
the authors' test starts; the score over the first 191 steps and over 300.
"""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from ltldog.data.pusht import episodes, load_demos
from ltldog.data.pusht_expert import ExpertConfig, solve
from ltldog.envs import pusht
from ltldog.envs.pusht_batch import BatchWorld
from ltldog.experiments.configs import for_maze
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_policy import H192, cached_arrays, ensure_policy, reward, run_episodes, world_states
from ltldog.paths import artifacts

OPEN_LOOP_STEPS = H192.executed  # 191


def roughness(actions: list[np.ndarray], first: int = 120) -> str:
    """Mean target motion per step and median second difference (px) of each sequence's
    first `first` actions."""
    a = [np.asarray(x, dtype=np.float64)[:first] for x in actions]
    step = np.concatenate([np.linalg.norm(np.diff(x, axis=0), axis=1) for x in a])
    bend = np.concatenate([np.linalg.norm(np.diff(x, 2, axis=0), axis=1) for x in a])
    return f"{step.mean():.1f} px / step, second difference {np.median(bend):.1f} px (median)"


def replay(actions: list[np.ndarray], first: np.ndarray, sigma: float, mode: str, rng) -> np.ndarray:
    """Scores (n,) of each episode's `actions` (T_i, 2) replayed from its first state `first`
    (n, 5) with perturbation `mode` of `sigma`: "noise" or "offset" (px), "smooth" (a centred
    moving average over sigma actions) or "stride" (every sigma-th action kept, the rest
    interpolated linearly between them); an episode shorter than
    191 steps holds its last action."""
    n, steps = len(actions), max(OPEN_LOOP_STEPS, max(map(len, actions)))
    plan = np.stack([np.concatenate([a, np.repeat(a[-1:], steps - len(a), 0)]) for a in actions])
    if mode == "noise":
        plan = plan + rng.normal(0.0, sigma, plan.shape)
    elif mode == "smooth":  # a centred moving average over `sigma` actions
        w = int(sigma)
        padded = np.concatenate([np.repeat(plan[:, :1], w // 2, 1), plan, np.repeat(plan[:, -1:], w - 1 - w // 2, 1)], 1)
        kernel = np.ones(w) / w
        plan = np.stack([np.stack([np.convolve(p[:, d], kernel, mode="valid") for d in range(2)], 1) for p in padded])
    elif mode == "stride":
        knots = np.arange(0, steps, int(sigma))
        t = np.arange(steps)
        plan = np.stack([np.stack([np.interp(t, knots, p[knots, d]) for d in range(2)], 1) for p in plan])
    else:
        angle = rng.uniform(0, 2 * np.pi, n)
        plan = plan + sigma * np.stack([np.cos(angle), np.sin(angle)], 1)[:, None]
    world = BatchWorld(n)
    world.load(pusht.at_rest(first))
    states = [world_states(world)]
    for target in plan.transpose(1, 0, 2):
        world.step(target)
        states.append(world_states(world))
    return reward(np.stack(states, 1)).max(axis=1)


def solved(n_episodes: int, max_reach: float) -> tuple[list[np.ndarray], np.ndarray]:
    """(actions, first states) of the first `n_episodes` successes of the expert limited to
    `max_reach` px, from seeds 0, 1, ...; each seed's episode cached under `<artifacts>/rollouts`."""
    actions, first, seed = [], [], 0
    while len(actions) < n_episodes:
        run = cached_arrays(artifacts() / "rollouts" / f"expert-reach{max_reach:g}-seed{seed}.npz",
                            ("states", "actions", "success"),
                            lambda: solve(seed, config=ExpertConfig(max_reach=max_reach)))
        seed += 1
        if run["success"]:
            actions.append(run["actions"].astype(np.float64))
            first.append(run["states"][0].astype(np.float64))
    print(f"max_reach {max_reach:g} px: {n_episodes} successes of {seed} seeds")
    return actions, np.stack(first)


def replay_study(n_episodes: int, sigmas: list[float], strides: list[int], max_reach: float | None) -> None:
    if max_reach is None:
        name = for_maze(get_profile("laptop").policy, "h192").demos
        eps = episodes(load_demos(name))[:n_episodes]
        actions = [e["action"].astype(np.float64) for e in eps]
        first = np.stack([e["state"][0].astype(np.float64) for e in eps])
    else:
        name = f"the expert at max_reach {max_reach:g} px"
        actions, first = solved(n_episodes, max_reach)
    lengths = np.array([len(a) for a in actions])
    print(f"{len(actions)} demonstrations of {name!r}, {lengths.mean():.0f} +- {lengths.std():.0f} steps; "
          f"first 120 actions: {roughness(actions)}\n")
    print("| perturbation | sigma px (stride: actions) | score (mean +- std) | success % |\n|---|---|---|---|")
    for mode, values in (("noise", sigmas), ("offset", sigmas), ("smooth", strides), ("stride", strides)):
        for sigma in values:
            if mode != "noise" and sigma == 0:
                continue
            score = replay(actions, first, sigma, mode, np.random.default_rng(0))
            print(f"| {mode} | {sigma:g} | {score.mean():.3f} +- {score.std():.3f} | "
                  f"{100 * (score >= 1).mean():.0f} |", flush=True)


def replan_study(executed: list[int], n_starts: int, h16: bool) -> None:
    starts = get_profile("laptop").evaluation.pusht_seeds(n_starts)  # the authors' test starts
    if h16:  # the H16 policy at its own protocol, for comparison
        run = run_episodes(ensure_policy(get_profile("laptop"), "h16", progress=False), starts)
        print(f"H16 (8 of 16 actions per plan): score {run['score'].mean():.3f}; executed actions, "
              f"first 120: {roughness(list(run['actions']))}\n")
    policy = ensure_policy(get_profile("laptop"), "h192", progress=False)
    print("| actions executed per plan | plans | score, 191 steps | score, 300 steps | success % (300) | "
          "sampling s / episode | wall s | executed actions, first 120 |\n|---|---|---|---|---|---|---|---|")
    for k in executed:
        closed = k < OPEN_LOOP_STEPS
        policy.task = replace(H192, n_action_steps=k, closed_loop=closed, max_steps=300 if closed else OPEN_LOOP_STEPS)
        tic = time.perf_counter()
        run = run_episodes(policy, starts)
        rewards = reward(run["states"])
        s191, s300 = rewards[:, :OPEN_LOOP_STEPS + 1].max(1), rewards.max(1)
        print(f"| {k} | {-(-policy.task.max_steps // k)} | {s191.mean():.3f} +- {s191.std():.3f} | "
              f"{s300.mean():.3f} +- {s300.std():.3f} | {100 * (s300 >= 1).mean():.0f} | "
              f"{run['seconds_sampling'][0]:.2f} | {time.perf_counter() - tic:.0f} | "
              f"{roughness(list(run['actions']))} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=["replay", "replan"])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--sigmas", type=float, nargs="*", default=[0, 1, 2, 5, 10])
    ap.add_argument("--strides", type=int, nargs="*", default=[2, 4, 8])
    ap.add_argument("--executed", type=int, nargs="*", default=[OPEN_LOOP_STEPS, 48, 16, 8])
    ap.add_argument("--starts", type=int, default=50)
    ap.add_argument("--h16", action="store_true", help="replan: also run the H16 policy at its protocol")
    ap.add_argument("--max-reach", type=float, default=None, help="solve the demonstrations afresh at this reach")
    args = ap.parse_args()
    if args.study == "replay":
        replay_study(args.episodes, args.sigmas, args.strides, args.max_reach)
    else:
        replan_study(args.executed, args.starts, args.h16)


if __name__ == "__main__":
    main()
