"""Pictures: Maze2d mazes (walls, regions, goal, trajectories) and the PushT world (matplotlib)."""
from __future__ import annotations

from typing import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Rectangle

from .envs.maze2d import D4RL_SUCCESS_RADIUS, Maze
from .envs.regions import Square

REGION_COLOURS = plt.get_cmap("tab10").colors


def draw_maze(maze: Maze, trajectories: Sequence[np.ndarray] = (), *, ax: Axes | None = None,
              regions: Mapping[str, Square] | None = None, avoid: bool = False,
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


def _square(ax: Axes, r: Square, colour, name: str, alpha: float) -> None:
    h = r.half_size
    ax.add_patch(Rectangle((r.centre[0] - h, r.centre[1] - h), 2 * h, 2 * h, color=colour,
                           alpha=alpha, lw=0))
    ax.text(r.centre[0], r.centre[1], name, ha="center", va="center", fontsize=7)


def draw_pusht(state: np.ndarray, agent_path: np.ndarray | None = None, *, ax: Axes | None = None,
               title: str | None = None) -> Axes:
    """A PushT frame: the goal T (green), the T at `state` (grey), the agent (blue), the four
    regions p0..p3 (named) and an optional agent path (T, 2), in pixels (y down, as rendered)."""
    from matplotlib.patches import Polygon

    from .envs import pusht

    if ax is None:
        _, ax = plt.subplots(figsize=(3.2, 3.2))
    ax.add_patch(Rectangle((5, 5), 501, 501, fill=False, ec="0.6", lw=1))
    for pose, colour, alpha in ((pusht.GOAL_POSE, "limegreen", 0.35), (np.asarray(state)[2:5], "slategray", 0.9)):
        for x0, y0, x1, y1 in pusht.T_RECTS:
            corners = pusht.to_world(np.asarray(pose, float), np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
            ax.add_patch(Polygon(corners, color=colour, alpha=alpha, lw=0))
    for k, (name, r) in enumerate(pusht.REGIONS.items()):
        colour = REGION_COLOURS[k % len(REGION_COLOURS)]
        ax.add_patch(Circle(r.centre, r.radius, color=colour, alpha=0.35, lw=0))
        ax.text(*r.centre, name, ha="center", va="center", fontsize=7)
    if agent_path is not None and len(agent_path):
        path = np.asarray(agent_path)
        ax.plot(path[:, 0], path[:, 1], lw=1.0, color="royalblue", alpha=0.8)
    ax.add_patch(Circle(tuple(np.asarray(state)[:2]), pusht.AGENT_RADIUS, color="royalblue", lw=0))
    ax.set_xlim(0, 512)
    ax.set_ylim(512, 0)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=8)
    return ax


def pusht_strip(states: np.ndarray, n_frames: int = 6, *, title: str | None = None):
    """A strip of `n_frames` evenly spaced frames of an episode's states (T, 5), with the agent's path so far."""
    states = np.asarray(states)
    idx = np.linspace(0, len(states) - 1, n_frames).round().astype(int)
    fig, axes = plt.subplots(1, n_frames, figsize=(2.0 * n_frames, 2.2))
    for ax, i in zip(np.atleast_1d(axes), idx):
        draw_pusht(states[i], states[: i + 1, :2], ax=ax, title=f"step {i}")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def pusht_grid(episodes: dict[str, np.ndarray], n_frames: int = 6, *, title: str | None = None):
    """One row of `n_frames` evenly spaced frames per labelled episode (states (T, 5)), with the
    agent's path so far and the regions."""
    fig, axes = plt.subplots(len(episodes), n_frames, figsize=(1.9 * n_frames, 2.0 * len(episodes)), squeeze=False)
    for row, (label, states) in zip(axes, episodes.items()):
        states = np.asarray(states)
        idx = np.linspace(0, len(states) - 1, n_frames).round().astype(int)
        for ax, i in zip(row, idx):
            draw_pusht(states[i], states[: i + 1, :2], ax=ax, title=f"step {i}")
        row[0].set_ylabel(label, fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig
