"""Which planning horizon do the room formulas need? For every formula kind, goal and start cell
of the rooms study: the shortest route over free cells (4-neighbour moves) that satisfies the
formula and ends at the goal, in steps at the pace of the room's data (the expert's steps per
cell, measured on its goal-to-goal segments), and the share of trials that do not fit a horizon.

    python benchmarks/room_horizon.py [--horizons 256 384 512 640]

A plan can cut corners (diagonals) and so cover a route somewhat faster than cell by cell; a
route that does not fit in the horizon at the data's pace needs a plan faster than anything in
the data.
"""
from __future__ import annotations

import argparse
from itertools import permutations

import numpy as np

from ltldog.envs import rooms
from ltldog.envs.control import cell_distances
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.rooms import KINDS, room_goals, room_profile


def distances(maze, blocked: frozenset = frozenset()) -> dict:
    """{cell: {cell: 4-neighbour steps}} over the free cells, never entering `blocked`."""
    free = {tuple(c) for c in maze.free_cells} - set(blocked)
    return {source: cell_distances(maze, source, blocked) for source in free}


def pace(maze, d: dict, stream) -> float:
    """The data's steps per cell: segment steps / shortest cells (`d`) from segment start to its goal."""
    cell = lambda xy: tuple(int(v) for v in maze.xy_to_cell(np.asarray(xy)))  # noqa: E731
    ends = np.flatnonzero(stream.timeouts)
    starts = np.r_[0, ends[:-1] + 1]
    steps = cells = 0
    for lo, hi in zip(starts, ends):
        n = d[cell(stream.observations[lo, :2])].get(cell(stream.goals[hi]))
        if n:  # unreachable (a jump between streams) or zero-length segments are left out
            steps, cells = steps + hi - lo + 1, cells + n
    return steps / cells


def route_cells(d: dict, avoiding: dict, kind: str, a, b, start, goal) -> float:
    """Cells of the shortest route from `start` to `goal` satisfying the kind over regions a, b;
    `d` the room's `distances`, `avoiding[r]` those that never enter region cell r."""
    inf = float("inf")
    if kind == "always_not":
        return avoiding[a][start].get(goal, inf) if start != a else inf
    if kind == "sequence":
        return d[start][a] + d[a][b] + d[b][goal]
    if kind == "visit_all":
        return min(d[start][a] + d[a][b] + d[b][goal], d[start][b] + d[b][a] + d[a][goal])
    return avoiding[b][start].get(a, inf) + d[a][goal]  # !b U a: reach a before b, then go anywhere


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", type=int, nargs="+", default=[256, 384, 512, 640])
    args = ap.parse_args()
    base = get_profile("laptop")
    print("| room | kind | data steps per cell | route cells: mean | max | "
          + " | ".join(f"no fit at {h} %" for h in args.horizons) + " |")
    print("|---" * (5 + len(args.horizons)) + "|")
    for name in rooms.ROOMS:
        maze = rooms.make(name)
        region = {r: tuple(int(v) for v in maze.xy_to_cell(np.asarray(s.centre))) for r, s in maze.regions.items()}
        starts = [tuple(c) for c in maze.free_cells if tuple(c) not in maze.region_cells()]
        d = distances(maze)
        avoiding = {cell: distances(maze, frozenset([cell])) for cell in region.values()}
        goals = room_goals(base, maze)
        steps_per_cell = pace(maze, d, ensure_dataset(room_profile(base, name), name, 0, progress=False))
        pairs = {"always_not": [(r, r) for r in region], "visit_all": [p for p in permutations(region, 2) if p[0] < p[1]],
                 "sequence": list(permutations(region, 2)), "avoid_until": list(permutations(region, 2))}
        for kind in KINDS:
            cells = np.array([route_cells(d, avoiding, kind, region[a], region[b], s, g) for a, b in pairs[kind]
                              for g in goals for s in starts])
            fails = [100 * np.mean(cells * steps_per_cell > h) for h in args.horizons]
            print(f"| {name} | {kind} | {steps_per_cell:.1f} | {cells.mean():.1f} | {cells.max():.0f} | "
                  + " | ".join(f"{f:.0f}" for f in fails) + " |")


if __name__ == "__main__":
    main()
