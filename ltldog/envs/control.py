"""Low-level controllers for Maze2d and the rollout that executes a plan.

- `WaypointController`: D4RL's data-collection expert (d4rl/pointmaze/waypoint_controller.py):
  a shortest cell path to the goal (BFS on the grid, equal to D4RL's Q-iteration on a
  deterministic grid); each intermediate waypoint is D4RL's qpos (i, j) - 0.2 U(0,1) per
  axis (in world xy: between the cell centre and 0.2 towards +x, -y), action =
  clip(10 (wp - pos) - vel, -1, 1), next waypoint within 0.1, done within 0.1 of the goal.
- `C1`: Diffuser's tracker (clear-nus/ltldog maze2d/scripts/test_maze2d.py): at step t aim
  at plan[t+1]: action = (wp_pos - pos) + (wp_vel - vel); past the plan's end hold the
  last state with zero velocity.
- `C2`: the paper's conservative controller (not in the authors' code): visit every
  waypoint in order with a PD law, moving on only within `threshold`, then hold the goal.
  The gains default to the tables' (`ltldog.experiments.configs.C2Config`).

- `point_mass_model` and `c1_tracked`: a linear model of the point mass away from walls,
  fitted on simulated steps, and the states C1 reaches tracking a plan under it,
  differentiable in the plan (so a guide can judge what C1 will execute); `WallBounds` adds
  the walls' contacts to it.

States are world-frame (x, y, vx, vy); plans are (H, 4) arrays of such states.
"""
from __future__ import annotations

import functools
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import torch

from .maze2d import Maze


def shortest_cell_path(maze: Maze, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]]:
    """BFS over free cells with 4-neighbour moves; [start, ..., goal]."""
    for name, cell in (("start", start), ("goal", goal)):
        if maze.map[cell] != 0:
            raise ValueError(f"{name} cell {cell} is a wall in {maze.name}")
    parent = {goal: None}
    queue = deque([goal])
    while queue:
        c = queue.popleft()
        if c == start:
            break
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (c[0] + di, c[1] + dj)
            if maze.map[n] == 0 and n not in parent:
                parent[n] = c
                queue.append(n)
    path, c = [], start
    while c is not None:
        path.append(c)
        c = parent[c]
    return path


def cell_distances(maze: Maze, source: tuple[int, int], blocked: frozenset = frozenset()) -> dict[tuple[int, int], int]:
    """{free cell: 4-neighbour steps from `source`} (BFS), never entering a cell of `blocked`."""
    free = {tuple(c) for c in maze.free_cells} - set(blocked)
    dist, queue = {source: 0}, deque([source])
    while queue:
        c = queue.popleft()
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (c[0] + di, c[1] + dj)
            if n in free and n not in dist:
                dist[n] = dist[c] + 1
                queue.append(n)
    return dist


def pd_action(target: np.ndarray, state: np.ndarray, p: float, d: float) -> np.ndarray:
    """clip(p (target - pos) - d vel, -1, 1)."""
    return np.clip(p * (target - state[:2]) - d * state[2:4], -1.0, 1.0)


@dataclass
class WaypointController:
    """D4RL's expert: follow a jittered shortest cell path to `goal_xy`."""

    maze: Maze
    rng: np.random.Generator
    p_gain: float = 10.0
    d_gain: float = 1.0
    threshold: float = 0.1
    jitter: float = 0.2
    _waypoints: list[np.ndarray] = field(default_factory=list, repr=False)
    _goal: np.ndarray | None = field(default=None, repr=False)

    def set_goal(self, goal_xy: np.ndarray, pos: np.ndarray) -> None:
        cells = shortest_cell_path(self.maze, tuple(self.maze.xy_to_cell(pos)),
                                   tuple(self.maze.xy_to_cell(goal_xy)))
        # D4RL aims at qpos (i, j) - 0.2 U(0,1) per axis, in its own frame
        jitter = self.jitter * self.rng.random((len(cells), 2))
        self._waypoints = [self.maze.d4rl_to_xy(np.array(c) - jitter[k])
                           for k, c in enumerate(cells[1:-1])]
        self._goal = np.asarray(goal_xy, dtype=float)
        self._waypoints.append(self._goal)

    def done(self, state: np.ndarray) -> bool:
        return self._goal is not None and np.linalg.norm(state[:2] - self._goal) <= self.threshold

    def action(self, state: np.ndarray) -> np.ndarray:
        while len(self._waypoints) > 1 and np.linalg.norm(state[:2] - self._waypoints[0]) <= self.threshold:
            self._waypoints.pop(0)
        return pd_action(self._waypoints[0], state, self.p_gain, self.d_gain)


class C1:
    """Diffuser's open-loop tracker of a plan (H, 4)."""

    def __init__(self, plan: np.ndarray) -> None:
        self.plan = np.asarray(plan, dtype=float)
        self.t = 0
        self._hold = np.r_[self.plan[-1, :2], 0.0, 0.0]  # after the plan: its last position, at rest

    def action(self, state: np.ndarray) -> np.ndarray:
        t = self.t + 1
        wp = self.plan[t] if t < len(self.plan) else self._hold
        self.t += 1
        return (wp[:2] - state[:2]) + (wp[2:4] - state[2:4])


class C2:
    """Visit every waypoint of a plan (H, 4) in order with a PD law, then hold the last one."""

    def __init__(self, plan: np.ndarray, threshold: float = 0.1, p_gain: float = 30.0,
                 d_gain: float = 1.0) -> None:
        self.plan = np.asarray(plan, dtype=float)
        self.threshold, self.p_gain, self.d_gain = threshold, p_gain, d_gain
        self.k = 1 if len(self.plan) > 1 else 0

    def action(self, state: np.ndarray) -> np.ndarray:
        while self.k < len(self.plan) - 1 and (
                np.linalg.norm(state[:2] - self.plan[self.k, :2]) <= self.threshold):
            self.k += 1
        return pd_action(self.plan[self.k, :2], state, self.p_gain, self.d_gain)


CONTROLLERS = {"C1": C1, "C2": C2}


@functools.lru_cache(maxsize=None)
def point_mass_model(maze_name: str = "umaze", steps: int = 5000, seed: int = 0) -> np.ndarray:
    """W (6, 4): next state = [x, y, vx, vy, ax, ay] @ W, the point mass's one-step dynamics
    (actions clipped to [-1, 1]) by least squares on `steps` simulated steps of random actions
    (each held 10 steps, a new free-cell start every 50), those 0.15 or more from any wall."""
    from .maze2d import make

    maze, rng = make(maze_name), np.random.default_rng(seed)
    env = maze.env()
    rows, targets = [], []
    try:
        env.reset(seed=seed)
        state = None
        for t in range(steps):
            if t % 50 == 0:
                state = env.set_state(np.r_[maze.d4rl_start(rng)[:2], 0.0, 0.0])["observation"].copy()
            if t % 10 == 0:
                action = rng.uniform(-1, 1, 2)
            nxt = env.step(action)[0]["observation"].copy()
            if maze.is_free(state[:2], 0.15) and maze.is_free(nxt[:2], 0.15):
                rows.append(np.r_[state, action])
                targets.append(nxt)
            state = nxt
    finally:
        env.close()
    return np.linalg.lstsq(np.array(rows), np.array(targets), rcond=None)[0]


BALL_RADIUS = 0.1  # the point mass's sphere (gymnasium-robotics assets/point/point.xml)


@dataclass(frozen=True)
class WallBounds:
    """Per cell, `table` (rows, cols, 4): the interval [x_lo, x_hi] x [y_lo, y_hi] the ball's
    centre can reach from inside that cell before touching a wall beside it (+-inf where the side
    is open)."""
    table: torch.Tensor
    rows: int
    cols: int

    @classmethod
    def of(cls, maze: Maze, radius: float = BALL_RADIUS) -> "WallBounds":
        rows, cols = maze.map.shape
        wall = np.pad(np.asarray(maze.map) == 1, 1, constant_values=True)  # outside the map is wall
        x, y = maze.cell_to_xy(*np.indices((rows, cols)))  # cell centres; cells are 1 x 1
        sides = [(wall[1:-1, :-2], x - 0.5 + radius, -np.inf), (wall[1:-1, 2:], x + 0.5 - radius, np.inf),
                 (wall[2:, 1:-1], y - 0.5 + radius, -np.inf), (wall[:-2, 1:-1], y + 0.5 - radius, np.inf)]
        table = np.stack([np.where(closed, face, open_) for closed, face, open_ in sides], -1)
        return cls(torch.as_tensor(table), rows, cols)

    def like(self, x: torch.Tensor) -> "WallBounds":
        """The same bounds in `x`'s dtype and device."""
        return WallBounds(self.table.to(x), self.rows, self.cols)

    def contact(self, before: torch.Tensor, after: torch.Tensor) -> torch.Tensor:
        """States (B, 4) one step apart -> `after` with each coordinate that crossed a wall face
        of `before`'s cell held on the face and its velocity into the wall removed (a frictionless,
        inelastic contact; wall corners are not modelled)."""
        # the cell (row i, column j) holding `before`, as `Maze.xy_to_cell`
        j = torch.floor(before[:, 0].detach() + self.cols / 2).long().clamp(0, self.cols - 1)
        i = torch.floor(self.rows / 2 - before[:, 1].detach()).long().clamp(0, self.rows - 1)
        lim = self.table[i, j]
        pos = after[:, :2].clamp(lim[:, 0::2], lim[:, 1::2])
        vel = after[:, 2:]
        vel = torch.where(after[:, :2] < lim[:, 0::2], vel.clamp(min=0.0), vel)
        vel = torch.where(after[:, :2] > lim[:, 1::2], vel.clamp(max=0.0), vel)
        return torch.cat([pos, vel], -1)


def c1_tracked(plans: torch.Tensor, model: np.ndarray, walls: WallBounds | None = None) -> torch.Tensor:
    """(B, T, 4) raw-step world plans -> (B, T, 4) the states C1 reaches tracking each from its
    first state under the linear `model` (`point_mass_model`), differentiable in the plans;
    with `walls`, each step also stops at the walls of the cell it starts in (`WallBounds`)."""
    W = torch.as_tensor(model, dtype=plans.dtype, device=plans.device)
    walls = None if walls is None else walls.like(plans)
    x, out = plans[:, 0], [plans[:, 0]]
    for t in range(1, plans.shape[1]):
        action = ((plans[:, t, :2] - x[:, :2]) + (plans[:, t, 2:4] - x[:, 2:4])).clamp(-1.0, 1.0)
        nxt = torch.cat([x, action], -1) @ W
        x = nxt if walls is None else walls.contact(x, nxt)
        out.append(x)
    return torch.stack(out, 1)


D4RL_REF_SCORES = {"umaze": (23.85, 161.86), "medium": (13.13, 277.39), "large": (6.7, 273.99)}


@dataclass(frozen=True)
class Rollout:
    """An executed episode. states (T+1, 4), actions (T, 2), rewards (T,), labels (T+1, P)."""

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    labels: np.ndarray
    total_reward: float
    score: float  # D4RL normalised score x 100 (NaN in a maze D4RL has none for: the rooms)


def normalized_score(maze: Maze, total_reward: float) -> float:
    """D4RL's normalised score (x 100) from the registered reference returns (NaN where D4RL
    registers none, e.g. the rooms)."""
    if maze.name not in D4RL_REF_SCORES:
        return float("nan")
    lo, hi = D4RL_REF_SCORES[maze.name]
    return 100.0 * (total_reward - lo) / (hi - lo)


def rollout(maze: Maze, plan: np.ndarray, controller: str = "C1", seed: int = 0,
            steps: int | None = None, env=None, **controller_kwargs) -> Rollout:
    """Execute `plan` (H, 4) from its first state with controller "C1" or "C2".

    `env` (from `maze.env()`) may be passed to reuse one simulator across many rollouts.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; choose one of {sorted(CONTROLLERS)}")
    plan = np.asarray(plan, dtype=float)
    if plan.ndim != 2 or plan.shape[1] != 4:
        raise ValueError(f"plan must be (H, 4) world states (x, y, vx, vy), got {plan.shape}")
    ctrl = CONTROLLERS[controller](plan, **controller_kwargs)
    own = env is None
    env = maze.env() if own else env
    env.reset(seed=seed)
    obs = env.set_state(plan[0])
    states, actions, rewards = [obs["observation"].copy()], [], []
    for _ in range(steps or maze.max_episode_steps):
        a = ctrl.action(states[-1])
        obs, r, _, _, _ = env.step(a)
        states.append(obs["observation"].copy())
        actions.append(np.clip(a, -1, 1))
        rewards.append(r)
    if own:
        env.close()
    states_arr = np.asarray(states)
    total = float(np.sum(rewards))
    return Rollout(states_arr, np.asarray(actions), np.asarray(rewards),
                   maze.label(states_arr[:, :2]).numpy(), total, normalized_score(maze, total))
