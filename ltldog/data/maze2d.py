"""Maze2d datasets regenerated in the simulator, stored with Minari.

`generate(maze, n_steps, seed)` follows D4RL's recipe (Farama-Foundation/D4RL
scripts/generation/generate_maze2d_datasets.py; reference/environments-and-data.md §5.3,
§7): one continuous stream, the agent reset once, the expert (`WaypointController`) driving
to uniformly random free cells (D4RL's `set_target`: qpos (i, j) + U(-0.1, 0.1)), a new
goal when within 0.1 of the current one or after `max_episode_steps` steps; optional N(0, noise^2) action noise (D4RL v1 likely none,
Minari 0.5). States are world-frame (x, y, vx, vy).

`save_minari` cuts the stream at its goal switches into episodes and writes it with
Minari's own API (under `<artifacts>/minari` unless MINARI_DATASETS_PATH says otherwise); `load_stream` reads such a dataset (or an official `D4RL/pointmaze/*`
dataset in the user's Minari cache) back into one stream.
"""
from __future__ import annotations

import contextlib
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
from tqdm import tqdm

from ..envs.control import WaypointController
from ..envs.maze2d import Maze
from ..paths import artifacts


@dataclass(frozen=True)
class Stream:
    """A continuous Maze2d stream of N steps.

    observations (N + 1, 4) world (x, y, vx, vy); actions (N, 2); goals (N, 2) the goal
    pursued at each step; timeouts (N,) bool, True at the last step before a goal switch.
    """

    observations: np.ndarray
    actions: np.ndarray
    goals: np.ndarray
    timeouts: np.ndarray
    steps_per_second: float = float("nan")

    def __len__(self) -> int:
        return len(self.actions)

    def episodes(self) -> list[slice]:
        """Step slices between goal switches (the last may be unfinished)."""
        ends = np.flatnonzero(self.timeouts) + 1
        starts = np.r_[0, ends]
        ends = np.r_[ends, len(self)]
        return [slice(int(s), int(e)) for s, e in zip(starts, ends) if e > s]


def generate(maze: Maze, n_steps: int, seed: int, *, noise: float = 0.0,
             progress: bool = True) -> Stream:
    """One D4RL-style stream of `n_steps` expert steps in `maze`."""
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    rng = np.random.default_rng(seed)
    env = maze.env()
    env.reset(seed=seed)
    state = env.set_state(maze.d4rl_start(rng))["observation"]  # D4RL's reset_model
    cells = maze.free_cells
    expert = WaypointController(maze, rng)

    def new_goal(pos):
        goal = maze.d4rl_cell_xy(*cells[rng.integers(len(cells))]) + rng.uniform(-0.1, 0.1, 2)
        expert.set_goal(goal, pos)
        return goal

    goal = new_goal(state[:2])
    observations = np.empty((n_steps + 1, 4))
    actions = np.empty((n_steps, 2))
    goals = np.empty((n_steps, 2))
    timeouts = np.zeros(n_steps, dtype=bool)
    observations[0] = state
    since, start = 0, time.perf_counter()
    for t in tqdm(range(n_steps), desc=f"maze2d-{maze.name}", disable=not progress, mininterval=1):
        action = expert.action(state)
        if noise > 0:
            action = np.clip(action + noise * rng.standard_normal(2), -1.0, 1.0)
        obs, *_ = env.step(action)
        state, since = obs["observation"], since + 1
        observations[t + 1], actions[t], goals[t] = state, action, goal
        if expert.done(state) or since >= maze.max_episode_steps:
            timeouts[t], since = True, 0
            goal = new_goal(state[:2])
    env.close()
    rate = n_steps / (time.perf_counter() - start)
    return Stream(observations, actions, goals, timeouts, rate)


def concat_streams(parts: list[Stream]) -> Stream:
    """Separate streams as one: each but the last loses its final observation, so its last
    action is followed by the next stream's first state (a jump, at which `timeouts` is set
    and `data.windows.goal_region_paths` cuts, so no window spans two streams)."""
    if len(parts) == 1:
        return parts[0]
    obs = [p.observations[:-1] for p in parts[:-1]] + [parts[-1].observations]
    timeouts = [p.timeouts.copy() for p in parts]
    for t in timeouts[:-1]:
        t[-1] = True
    return Stream(np.concatenate(obs), np.concatenate([p.actions for p in parts]),
                  np.concatenate([p.goals for p in parts]), np.concatenate(timeouts))


def save_minari(stream: Stream, maze: Maze, dataset_id: str, *, seed: int | None = None):
    """Write `stream` as a Minari dataset (one episode per goal), replacing an older one,
    under MINARI_DATASETS_PATH if set, else `<artifacts>/minari` (never `~/.minari` unasked)."""
    if not os.environ.get("MINARI_DATASETS_PATH"):
        with minari_home(artifacts() / "minari"):
            return save_minari(stream, maze, dataset_id, seed=seed)
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer

    if dataset_id in minari.list_local_datasets():
        minari.delete_dataset(dataset_id)
    buffers = []
    for k, sl in enumerate(stream.episodes()):
        obs = stream.observations[sl.start : sl.stop + 1]
        goal = np.vstack([stream.goals[sl], stream.goals[sl.stop - 1 : sl.stop]])
        n = sl.stop - sl.start
        truncations = np.zeros(n, dtype=bool)
        truncations[-1] = True
        buffers.append(EpisodeBuffer(
            id=k,
            observations={"observation": obs, "achieved_goal": obs[:, :2].copy(), "desired_goal": goal},
            actions=stream.actions[sl].astype(np.float32),
            rewards=(np.linalg.norm(obs[1:, :2] - maze.goal_xy, axis=1) <= 0.5).astype(np.float64),
            terminations=np.zeros(n, dtype=bool),
            truncations=truncations,
            infos={},
        ))
    env = maze.env()
    try:
        with warnings.catch_warnings():  # Minari asks for author and permalink metadata
            warnings.filterwarnings("ignore", message=".*is set to None", category=UserWarning)
            return minari.create_dataset_from_buffers(
                dataset_id=dataset_id, buffer=buffers, env=env,
                algorithm_name="ltldog.envs.control.WaypointController (D4RL recipe)",
                description=f"D4RL-style maze2d-{maze.name} stream regenerated in "
                            f"gymnasium-robotics (seed {seed}, {len(stream)} steps)",
            )
    finally:
        env.close()


@contextlib.contextmanager
def minari_home(root: Path) -> Iterator[None]:
    """Point Minari at `root` for the duration of the block (Minari reads the environment)."""
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


def load_stream(dataset_id: str) -> Stream:
    """Read a Minari PointMaze dataset back into one continuous stream: from
    MINARI_DATASETS_PATH if set, else from `<artifacts>/minari` if `save_minari` put it there,
    else from Minari's own cache (e.g. an official `D4RL/pointmaze/*` download)."""
    ours = artifacts() / "minari"
    if not os.environ.get("MINARI_DATASETS_PATH") and (ours / dataset_id).is_dir():
        with minari_home(ours):
            return load_stream(dataset_id)
    import minari

    dataset = minari.load_dataset(dataset_id)
    obs, actions, goals, timeouts = [], [], [], []
    for k, episode in enumerate(dataset.iterate_episodes()):
        o = episode.observations["observation"]
        obs.append(o if k == 0 else o[1:])
        actions.append(episode.actions)
        goals.append(episode.observations["desired_goal"][:-1])
        t = np.zeros(len(episode.actions), dtype=bool)
        t[-1] = True
        timeouts.append(t)
    return Stream(np.concatenate(obs), np.concatenate(actions), np.concatenate(goals),
                  np.concatenate(timeouts))


def sample_episodes(stream: Stream, n: int, seed: int = 0) -> list[np.ndarray]:
    """n random goal-reaching episodes of `stream` as (T, 4) state arrays (for pictures)."""
    episodes = stream.episodes()[:-1] or stream.episodes()
    picks = np.random.default_rng(seed).choice(len(episodes), size=min(n, len(episodes)), replace=False)
    return [stream.observations[episodes[k].start : episodes[k].stop + 1] for k in picks]
