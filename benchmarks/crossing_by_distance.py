"""Where unguided plans cross walls: by the start's cell distance to the goal, against the
distances the training windows span, and by plan length.

    python benchmarks/crossing_by_distance.py MAZE[:STEPS[:COOLDOWN]] [--knots 20 24 28]
        [--starts 200] [--seeds 0 1 2]
    e.g. ... medium   (the laptop profile's planner)   ... large:26000:4000   (a shelved one)

The planner is the laptop profile's, or with STEPS training steps (and a cool-down of COOLDOWN)
restored from the shelf of trainings under way (`benchmarks/state/`) or the artifact cache
(trained if in neither). From `--starts` random starts (the planner check's draw, seed 1) it
prints the shortest cell distance (BFS, 4-neighbour moves) from each training window's first
to its last knot, as quantiles, beside the same distance from the starts to the goal; then one
markdown row per plan length (`--knots`; default the trained one) and sampling seed: the share
of plans crossing a wall and reaching the goal, and the crossing share per band of the starts'
distance to the goal. The planner samples other lengths than it was trained on because the
temporal U-Net is convolutional; such rows are a probe, not the protocol.
"""
from __future__ import annotations

import argparse

import numpy as np

from ltldog.data.windows import WindowDataset
from ltldog.envs.control import cell_distances
from ltldog.envs.maze2d import Maze
from ltldog.experiments import maze_planning as mp
from ltldog.experiments import shipped
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.planner import ensure_planner, planner_folder
from ltldog.experiments.profiles import Profile, get_profile

BANDS = ((1, 2), (3, 5), (6, 8), (9, 11), (12, 15), (16, 40))


def cell_of(maze: Maze, xy: np.ndarray) -> tuple[int, int]:
    return tuple(int(v) for v in maze.xy_to_cell(xy))


def profile_for(spec: str) -> tuple[Profile, str]:
    """The laptop profile for `MAZE[:STEPS[:COOLDOWN]]`, the planner restored from the shelf
    when the cache lacks it."""
    maze, *rest = spec.split(":")
    profile = get_profile("laptop")
    if rest:
        train = {"steps": {**profile.planner_train.steps, maze: int(rest[0])}, "checkpoint_every": 2000,
                 "eval_every": 2000, **({"cooldown": int(rest[1])} if len(rest) > 1 else {})}
        profile = profile.override(planner_train=train)
        folder, _ = planner_folder(profile, maze)
        if not (folder / "model.pt").exists():
            shipped.restore(folder, shipped.TRAINING_STATE)
    return profile, maze


def window_distances(profile: Profile, maze: Maze, n: int = 5000) -> np.ndarray:
    """BFS cell distance from first to last knot of `n` random training windows."""
    config = profile.planner_for(maze.name)
    stream = ensure_dataset(profile, maze.name, 0, progress=False)
    dataset = WindowDataset(stream, maze, config.knots, config.stride)
    first = dataset.starts[np.random.default_rng(0).choice(len(dataset), min(n, len(dataset)), replace=False)]
    last = first + (config.knots - 1) * config.stride
    tables: dict = {}
    out = []
    for a, b in zip(stream.observations[first, :2], stream.observations[last, :2]):
        source = cell_of(maze, a)
        tables.setdefault(source, cell_distances(maze, source))
        out.append(tables[source][cell_of(maze, b)])
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("planner", help="MAZE[:STEPS[:COOLDOWN]]")
    ap.add_argument("--knots", type=int, nargs="*", default=[])
    ap.add_argument("--starts", type=int, default=200)
    ap.add_argument("--seeds", type=int, nargs="*", default=[0])
    args = ap.parse_args()
    profile, name = profile_for(args.planner)
    planner = ensure_planner(profile, name, progress=False)
    maze = planner.maze
    to_goal = cell_distances(maze, tuple(maze.goal_cell))
    starts = mp.random_starts(maze, args.starts, seed=1)
    distance = np.array([to_goal[cell_of(maze, s[:2])] for s in starts])
    quantiles = (50, 90, 95, 99, 100)
    windows = window_distances(profile, maze)
    print(f"{args.planner}: trained on {planner.knots} knots; cell distance, quantiles {quantiles}: training windows "
          f"first to last knot {np.percentile(windows, quantiles).astype(int).tolist()}, starts to goal "
          f"{np.percentile(distance, quantiles).astype(int).tolist()}\n")
    bands = [(a, b) for a, b in BANDS if ((distance >= a) & (distance <= b)).any()]
    print("| knots | seed | cross % | reach % | " + " | ".join(
        f"cross %, distance {a}-{b} (n={((distance >= a) & (distance <= b)).sum()})" for a, b in bands) + " |")
    print("|---|---|---|---|" + "---|" * len(bands))
    for knots in args.knots or [planner.knots]:
        for seed in args.seeds:
            plans = planner.with_knots(knots).plan(starts, seed=seed)
            cross, reach = mp.crosses_wall(maze, plans), mp.reaches_goal(maze, plans)
            cells = [f"{100 * cross[(distance >= a) & (distance <= b)].mean():.0f}" for a, b in bands]
            print(f"| {knots} | {seed} | {100 * cross.mean():.0f} | {100 * reach.mean():.0f} | "
                  + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
