"""Maze2d: gymnasium-robotics PointMaze (MuJoCo) with D4RL's task settings and LTLDoG's regions.

Frames (reference/environments-and-data.md §5.5):
- cell (i, j): row i, column j of `map` (1 = wall);
- world xy: gymnasium-robotics coordinates, origin at the maze centre, x along columns,
  y against rows: x = j + 0.5 - W/2, y = H/2 - i - 0.5 (maze_size_scaling 1);
- D4RL qpos (r, c): D4RL's frame, in which the authors wrote their regions and goals; the
  centre of cell (i, j) is at (i - 0.2, j - 0.2), so x = c + 0.7 - W/2, y = H/2 - 0.7 - r.
  Velocities and actions rotate the same way: (vx, vy) = (v_c, -v_r).

Task settings follow D4RL's `maze2d-{umaze,medium,large}-v1`: a fixed goal at the G cell
(umaze (1,1), medium (6,6), large (7,9); `reset_target=False` for all three, medium
included, per D4RL `d4rl/pointmaze/__init__.py`), episodes of 300/600/800 steps, and a
sparse reward of 1 while within 0.5 of the goal (gymnasium-robotics' own uses 0.45).
D4RL places its goal, its starts and its expert's waypoints at integer cells of its qpos
frame, 0.2 off the cell centres (towards +x, -y in world xy); this module and the data
expert keep that offset (`d4rl_cell_xy`), so regenerated data hugs the corridors as D4RL's
does and the authors' regions sit where they sat relative to the data.
"""
from __future__ import annotations

import contextlib
import io
import math
from functools import cached_property
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Mapping, Sequence

import gymnasium as gym
import numpy as np
import torch

from .regions import Square
from .regions import label as label_regions

U_MAZE = ((1, 1, 1, 1, 1), (1, 0, 0, 0, 1), (1, 1, 1, 0, 1), (1, 0, 0, 0, 1), (1, 1, 1, 1, 1))
MEDIUM_MAZE = (
    (1, 1, 1, 1, 1, 1, 1, 1), (1, 0, 0, 1, 1, 0, 0, 1), (1, 0, 0, 1, 0, 0, 0, 1),
    (1, 1, 0, 0, 0, 1, 1, 1), (1, 0, 0, 1, 0, 0, 0, 1), (1, 0, 1, 0, 0, 1, 0, 1),
    (1, 0, 0, 0, 1, 0, 0, 1), (1, 1, 1, 1, 1, 1, 1, 1),
)
LARGE_MAZE = (
    (1,) * 12, (1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1), (1, 0, 1, 1, 0, 1, 0, 1, 0, 1, 0, 1),
    (1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1), (1, 0, 1, 1, 1, 1, 0, 1, 1, 1, 0, 1),
    (1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 0, 1), (1, 1, 0, 1, 0, 1, 0, 1, 0, 1, 1, 1),
    (1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1), (1,) * 12,
)
BALL_RADIUS = 0.1  # the point's sphere (point.xml)
D4RL_SUCCESS_RADIUS = 0.5

# The authors' regions p0..p5 in D4RL qpos (row, col) with their half-side
# (clear-nus/ltldog maze2d/config/maze2d_constraints.py; reference/official-code.md §3).
AUTHORS_REGIONS_D4RL = {
    "umaze": (0.25, [(0.55, 3.05), (1.05, 3.05), (1.55, 3.05), (2.05, 3.05), (2.55, 3.05), (3.05, 3.05)]),
    "medium": (0.25, [(1.95, 1.15), (2.65, 3.15), (1.95, 4.45), (3.45, 1.95), (4.15, 3.65), (3.65, 4.45)]),
    "large": (0.5, [(3, 2), (2, 4), (2, 6), (6, 6), (5, 7), (5, 9)]),
}
# Maze2d-Large avoidance blocks (Table I); not in the authors' code. Whole cells, chosen by
# search over triples of free cells: most free cells whose shortest path to the goal
# crosses a block, subject to every other free cell still reaching the goal, one block per
# part of the maze from left to right (left wing, central column, right column).
LARGE_AVOID_CELLS = {"pl": (3, 3), "pm": (4, 6), "pr": (2, 10)}  # the paper's p_L, p_M, p_R


@dataclass(frozen=True, eq=False)
class Maze:
    """One Maze2d task; see the module docstring for frames and settings."""

    name: str
    env_id: str
    map: np.ndarray = field(repr=False)  # (rows, cols) int, 1 = wall
    goal_cell: tuple[int, int]
    max_episode_steps: int
    regions: Mapping[str, Square] = field(repr=False)
    avoid_regions: Mapping[str, Square] = field(repr=False)
    custom_map: bool = False  # gymnasium-robotics builds `map` (not env_id's own layout): the rooms
    starts_clear_of_regions: bool = False  # random starts are drawn outside every region (the rooms)

    def region_cells(self) -> set[tuple[int, int]]:
        """The cells holding the regions' centres."""
        return {tuple(int(v) for v in self.xy_to_cell(np.array(r.centre))) for r in self.regions.values()}

    def with_goal(self, cell: tuple[int, int]) -> "Maze":
        """The same maze with its goal at free cell `cell` (D4RL's 0.2 offset kept)."""
        i, j = (int(v) for v in cell)
        if not (0 <= i < self.rows and 0 <= j < self.cols) or self.map[i, j] != 0:
            raise ValueError(f"goal cell {cell} of maze {self.name!r} is not a free cell")
        return replace(self, goal_cell=(i, j))

    @property
    def rows(self) -> int:
        return self.map.shape[0]

    @property
    def cols(self) -> int:
        return self.map.shape[1]

    @cached_property
    def goal_xy(self) -> np.ndarray:
        """D4RL's target: the integer G cell in D4RL's qpos frame, i.e. 0.2 off the cell
        centre towards +x and -y (D4RL compares qpos with integer cells throughout). Read-only
        and computed once (every simulator step reads it)."""
        goal = self.d4rl_to_xy(self.goal_cell)
        goal.setflags(write=False)
        return goal

    def d4rl_cell_xy(self, i: float, j: float) -> np.ndarray:
        """World xy of D4RL's point for cell (i, j): qpos (i, j), 0.2 off the cell centre."""
        return self.d4rl_to_xy((i, j))

    @property
    def free_cells(self) -> list[tuple[int, int]]:
        return [(int(i), int(j)) for i, j in np.argwhere(self.map == 0)]

    def cell_to_xy(self, i: float, j: float) -> np.ndarray:
        """World xy of the centre of cell (i, j) (fractional cells allowed)."""
        return np.array([j + 0.5 - self.cols / 2, self.rows / 2 - i - 0.5])

    def xy_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world xy -> (..., 2) int cell (row, col) containing it."""
        xy = np.asarray(xy, dtype=float)
        j = np.floor(xy[..., 0] + self.cols / 2)
        i = np.floor(self.rows / 2 - xy[..., 1])
        return np.stack([i, j], -1).astype(int)

    def d4rl_to_xy(self, p: np.ndarray) -> np.ndarray:
        """(..., 2) D4RL qpos (row, col) -> world xy."""
        p = np.asarray(p, dtype=float)
        return np.stack([p[..., 1] + 0.7 - self.cols / 2, self.rows / 2 - 0.7 - p[..., 0]], -1)

    def xy_to_d4rl(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world xy -> D4RL qpos (row, col)."""
        xy = np.asarray(xy, dtype=float)
        return np.stack([self.rows / 2 - 0.7 - xy[..., 1], xy[..., 0] - 0.7 + self.cols / 2], -1)

    @staticmethod
    def d4rl_to_xy_vector(v: np.ndarray) -> np.ndarray:
        """A D4RL velocity or action (row, col) -> world (x, y) components."""
        v = np.asarray(v, dtype=float)
        return np.stack([v[..., 1], -v[..., 0]], -1)

    @staticmethod
    def xy_to_d4rl_vector(v: np.ndarray) -> np.ndarray:
        """A world (x, y) velocity or action -> D4RL (row, col) components."""
        v = np.asarray(v, dtype=float)
        return np.stack([-v[..., 1], v[..., 0]], -1)

    def d4rl_start(self, rng: np.random.Generator) -> np.ndarray:
        """A start state (x, y, vx, vy) drawn as D4RL's `reset_model`: a uniform free cell as
        qpos (i, j), U(-0.1, 0.1) qpos jitter, and N(0, 0.1^2) velocity."""
        i, j = self.free_cells[rng.integers(len(self.free_cells))]
        xy = self.d4rl_cell_xy(i, j) + rng.uniform(-0.1, 0.1, 2)
        return np.r_[xy, 0.1 * rng.standard_normal(2)]

    def is_free(self, xy: np.ndarray, clearance: float = 0.0) -> np.ndarray:
        """(..., 2) -> (...) bool: the square of half-side `clearance` around xy touches no wall."""
        xy = np.asarray(xy, dtype=float)
        ok = np.ones(xy.shape[:-1], dtype=bool)
        for dx in (-clearance, clearance):
            for dy in (-clearance, clearance):
                cell = self.xy_to_cell(xy + np.array([dx, dy]))
                inside = (cell[..., 0] >= 0) & (cell[..., 0] < self.rows) & (cell[..., 1] >= 0) & (
                    cell[..., 1] < self.cols)
                ci, cj = np.clip(cell[..., 0], 0, self.rows - 1), np.clip(cell[..., 1], 0, self.cols - 1)
                ok &= inside & (self.map[ci, cj] == 0)
        return ok

    def label(self, xy: torch.Tensor | np.ndarray,
              regions: Mapping[str, Square] | Sequence[Square] | None = None) -> torch.Tensor:
        """Signed margins of positions to regions, in world units.

        xy: (..., 2) world positions, e.g. (B, T, 2); regions: default `self.regions`.
        Returns (..., P), column p > 0 strictly inside region p, differentiable in xy.
        """
        return label_regions(xy, self.regions if regions is None else regions)

    def avoidance(self) -> "Maze":
        """The same maze with its avoidance blocks as its propositions (Table I's task)."""
        if not self.avoid_regions:
            raise ValueError(f"maze {self.name!r} has no avoidance blocks (only 'large' has)")
        return replace(self, regions=self.avoid_regions)

    def env(self, seed: int | None = None, **kwargs):
        """A gymnasium PointMaze env with D4RL's goal and sparse reward (`D4RLTask`)."""
        with contextlib.redirect_stderr(io.StringIO()):  # its import prints a notice about Adroit envs
            import gymnasium_robotics  # registers PointMaze_* (imported here: it is slow)

        gym.register_envs(gymnasium_robotics)
        if self.custom_map:
            kwargs = {"maze_map": self.map.tolist(), **kwargs}
        base = gym.make(self.env_id, continuing_task=True, reset_target=False,
                        max_episode_steps=self.max_episode_steps, **kwargs)
        env = D4RLTask(base, self)
        if seed is not None:
            env.reset(seed=seed)
        return env


class D4RLTask(gym.Wrapper):
    """Goal pinned exactly at the maze's G cell (no noise); reward 1 within 0.5 of it (D4RL)."""

    def __init__(self, env: gym.Env, maze: Maze) -> None:
        super().__init__(env)
        self.maze = maze

    def reset(self, *, seed=None, options=None):
        options = {"goal_cell": np.array(self.maze.goal_cell), **(options or {})}
        obs, info = self.env.reset(seed=seed, options=options)
        inner = self.env.unwrapped
        inner.goal = self.maze.goal_xy.copy()
        inner.update_target_site_pos()
        return self._obs(obs), info

    def set_state(self, state: np.ndarray) -> dict:
        """Place the point at world state (x, y, vx, vy) and return the observation."""
        state = np.asarray(state, dtype=float)
        point = self.env.unwrapped.point_env
        point.set_state(state[:2].copy(), state[2:4].copy())
        return self._obs(self.env.unwrapped._get_obs(point._get_obs()[0]))

    def _obs(self, obs: dict) -> dict:
        return {**obs, "desired_goal": self.maze.goal_xy.copy()}

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        goal, at = self.maze.goal_xy, obs["achieved_goal"]
        dist = math.sqrt((at[0] - goal[0]) ** 2 + (at[1] - goal[1]) ** 2)
        reward = float(dist <= D4RL_SUCCESS_RADIUS)
        return self._obs(obs), reward, terminated, truncated, {**info, "success": reward > 0}


_SPECS = {
    "umaze": ("PointMaze_UMaze-v3", U_MAZE, (1, 1), 300),
    "medium": ("PointMaze_Medium-v3", MEDIUM_MAZE, (6, 6), 600),
    "large": ("PointMaze_Large-v3", LARGE_MAZE, (7, 9), 800),
}
NAMES = tuple(_SPECS)


def make(name: str) -> Maze:
    """The Maze2d task `umaze`, `medium` or `large`, or a room (`ltldog.envs.rooms`)."""
    from . import rooms

    if name in rooms.ROOMS:
        return rooms.make(name)
    if name not in _SPECS:
        raise ValueError(f"unknown maze {name!r}; choose one of {NAMES + rooms.ROOMS}")
    env_id, layout, goal, steps = _SPECS[name]
    grid = np.array(layout, dtype=np.int64)
    grid.setflags(write=False)
    proto = Maze(name, env_id, grid, goal, steps, MappingProxyType({}), MappingProxyType({}))
    half, centres = AUTHORS_REGIONS_D4RL[name]
    regions = {
        f"p{k}": Square(f"p{k}", tuple(float(v) for v in proto.d4rl_to_xy(c)), half)
        for k, c in enumerate(centres)
    }
    avoid = {}
    if name == "large":
        avoid = {n: Square(n, tuple(float(v) for v in proto.cell_to_xy(*c)), 0.5)
                 for n, c in LARGE_AVOID_CELLS.items()}
    return Maze(name, env_id, grid, goal, steps, MappingProxyType(regions), MappingProxyType(avoid))
