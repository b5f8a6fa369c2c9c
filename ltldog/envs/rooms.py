"""Rooms: the paper's lab and office (its robot-navigation study) as PointMaze layouts.

The paper plans for a quadruped in two scanned rooms (a lab that mimics a studio apartment:
a door, a kitchen and a narrow passageway; an office: a door and a seat among desks) and
trains on long navigation-stack trajectories to random goals. The scans are not public; these
layouts are drawn from the paper's description and pictures at PointMaze's resolution (one
cell = one world unit), with the same point mass and D4RL's expert as Maze2d:

- lab (6 x 8): a living area on the left and the kitchen side on the right, split by a wall
  with two openings: the narrow passageway (one cell, the short way) and the way round by the
  lower corridor; the door at the lower left.
- office (7 x 8): an open floor with four desk blocks; the seat between two desks, the door
  at the lower right and (this project's, for ordered pairs of three regions as in the lab)
  a printer at the upper left.

Regions are squares on whole cells (half-side 0.4, so a plan enters one by reaching into its
cell). Each room has a nominal goal cell (D4RL's fixed goal, where the training windows'
paths are cut, `data.windows.goal_region_paths`); trials pin their own goals
(`Maze.with_goal`). The scanned maps differ: walls here are whole cells, the rooms are
smaller (21-24 free cells), and the door is a region inside the room, not an opening.
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

from .maze2d import Maze
from .regions import Square

LAB = (
    (1, 1, 1, 1, 1, 1, 1, 1),
    (1, 0, 0, 0, 1, 0, 0, 1),
    (1, 0, 0, 0, 0, 0, 0, 1),
    (1, 0, 0, 0, 1, 1, 0, 1),
    (1, 0, 0, 0, 0, 0, 0, 1),
    (1, 1, 1, 1, 1, 1, 1, 1),
)
OFFICE = (
    (1, 1, 1, 1, 1, 1, 1, 1),
    (1, 0, 0, 0, 0, 0, 0, 1),
    (1, 0, 1, 1, 0, 1, 0, 1),
    (1, 0, 0, 0, 0, 0, 0, 1),
    (1, 0, 1, 0, 1, 1, 0, 1),
    (1, 0, 0, 0, 0, 0, 0, 1),
    (1, 1, 1, 1, 1, 1, 1, 1),
)
REGION_HALF = 0.4
# room -> (layout, nominal goal cell, episode steps, {region: cell})
_SPECS = {
    "lab": (LAB, (1, 1), 600, {"door": (4, 1), "kitchen": (1, 6), "passage": (2, 4)}),
    "office": (OFFICE, (1, 6), 600, {"door": (5, 6), "seat": (3, 3), "printer": (1, 1)}),
}
ROOMS = tuple(_SPECS)


def make(name: str) -> Maze:
    """The room `lab` or `office` as a `Maze` (its regions the room's named places)."""
    if name not in _SPECS:
        raise ValueError(f"unknown room {name!r}; choose one of {ROOMS}")
    layout, goal, steps, cells = _SPECS[name]
    grid = np.array(layout, dtype=np.int64)
    grid.setflags(write=False)
    empty = MappingProxyType({})
    proto = Maze(name, "PointMaze_UMaze-v3", grid, goal, steps, empty, empty, custom_map=True)
    regions = {n: Square(n, tuple(float(v) for v in proto.cell_to_xy(*c)), REGION_HALF) for n, c in cells.items()}
    return Maze(name, "PointMaze_UMaze-v3", grid, goal, steps, MappingProxyType(regions), empty, custom_map=True,
                starts_clear_of_regions=True)
