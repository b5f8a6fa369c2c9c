"""Pictures: Maze2d mazes with walls, regions, the goal and trajectories (matplotlib)."""
from __future__ import annotations

from typing import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Rectangle

from .envs.maze2d import D4RL_SUCCESS_RADIUS, Maze, Region

REGION_COLOURS = plt.get_cmap("tab10").colors


def draw_maze(maze: Maze, trajectories: Sequence[np.ndarray] = (), *, ax: Axes | None = None,
              regions: Mapping[str, Region] | None = None, avoid: bool = False,
              title: str | None = None, colours: Sequence | None = None) -> Axes:
    """Walls, regions (named), the goal (shaded, D4RL's 0.5 success radius) and trajectories.

    trajectories: arrays (T, >=2) of world xy (extra columns such as velocity are ignored).
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(0.55 * maze.cols + 1, 0.55 * maze.rows + 0.6))
    for i, j in np.argwhere(maze.map == 1):
        x, y = maze.cell_to_xy(i, j)
        ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, color="0.35", lw=0))
    shown = dict(maze.regions if regions is None else regions)
    for k, (name, r) in enumerate(shown.items()):
        _square(ax, r, REGION_COLOURS[k % len(REGION_COLOURS)], name, alpha=0.35)
    if avoid:
        for name, r in maze.avoid_regions.items():
            _square(ax, r, "red", name, alpha=0.5)
    ax.add_patch(Circle(tuple(maze.goal_xy), D4RL_SUCCESS_RADIUS, color="gold", alpha=0.45, lw=0))
    ax.text(*maze.goal_xy, "goal", ha="center", va="center", fontsize=7)
    for n, traj in enumerate(trajectories):
        traj = np.asarray(traj)
        colour = None if colours is None else colours[n % len(colours)]
        (line,) = ax.plot(traj[:, 0], traj[:, 1], lw=1.2, color=colour)
        ax.plot(*traj[0, :2], "o", ms=4, color=line.get_color())
        ax.plot(*traj[-1, :2], "*", ms=7, color=line.get_color())
    ax.set_xlim(-maze.cols / 2, maze.cols / 2)
    ax.set_ylim(-maze.rows / 2, maze.rows / 2)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title if title is not None else f"Maze2d {maze.name}")
    return ax


def _square(ax: Axes, r: Region, colour, name: str, alpha: float) -> None:
    h = r.half_size
    ax.add_patch(Rectangle((r.center[0] - h, r.center[1] - h), 2 * h, 2 * h, color=colour,
                           alpha=alpha, lw=0))
    ax.text(r.center[0], r.center[1], name, ha="center", va="center", fontsize=7)
