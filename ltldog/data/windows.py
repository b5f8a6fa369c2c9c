"""Goal-conditioned training windows over a Maze2d stream, and the limits normaliser.

As Diffuser/LTLDoG prepare D4RL maze2d (clear-nus/ltldog maze2d/diffuser/datasets;
reference/official-code.md §2): the stream is cut into paths wherever the agent leaves the
D4RL goal region (within 0.5 of the fixed goal at t, not at t+1: `maze2d_set_terminals`);
a window is H consecutive steps (optionally every `stride`-th step) of
[action (2), observation (4)] inside one path, normalised per column to [-1, 1] by the
dataset's limits; it is conditioned on its first and last observation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..envs.maze2d import D4RL_SUCCESS_RADIUS, Maze
from .maze2d import Stream

ACTION_DIM, OBS_DIM = 2, 4


def endpoint_conditions(x0, action_dim: int = ACTION_DIM) -> dict:
    """Inpainting targets of windows x0 (B, H, transition): their first and last observation."""
    return {0: x0[:, 0, action_dim:], x0.shape[1] - 1: x0[:, -1, action_dim:]}


@dataclass(frozen=True)
class LimitsNormalizer:
    """Per-column affine map of [low, high] onto [-1, 1]."""

    low: np.ndarray
    high: np.ndarray

    @classmethod
    def fit(cls, x: np.ndarray) -> "LimitsNormalizer":
        x = np.asarray(x, dtype=float).reshape(-1, np.shape(x)[-1])
        low, high = x.min(0), x.max(0)
        return cls(low, np.where(high > low, high, low + 1.0))

    def normalize(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * (np.asarray(x) - self.low) / (self.high - self.low) - 1.0

    def unnormalize(self, y: np.ndarray) -> np.ndarray:
        """Inverse map; values are clipped to [-1, 1] first, as Diffuser does."""
        return (np.clip(y, -1.0, 1.0) + 1.0) / 2.0 * (self.high - self.low) + self.low

    def state_dict(self) -> dict:
        return {"low": self.low.tolist(), "high": self.high.tolist()}

    @classmethod
    def from_state_dict(cls, d: dict) -> "LimitsNormalizer":
        return cls(np.asarray(d["low"], dtype=float), np.asarray(d["high"], dtype=float))


def goal_region_paths(stream: Stream, maze: Maze) -> list[slice]:
    """Step slices ending where the agent leaves D4RL's goal region (`maze2d_set_terminals`)."""
    inside = np.linalg.norm(stream.observations[:-1, :2] - maze.goal_xy, axis=1) <= D4RL_SUCCESS_RADIUS
    leaves = np.flatnonzero(inside[:-1] & ~inside[1:]) + 1
    bounds = np.r_[0, leaves, len(stream)]
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


class WindowDataset:
    """Windows of `horizon` steps (every `stride`-th) within goal-region paths.

    item k: {"trajectory": (horizon, 6) float32 normalised [action, observation],
             "cond": {0: (4,) first observation, horizon - 1: (4,) last}} (normalised).
    """

    def __init__(self, stream: Stream, maze: Maze, horizon: int, stride: int = 1,
                 normalizer: LimitsNormalizer | None = None) -> None:
        if horizon < 2 or stride < 1:
            raise ValueError(f"need horizon >= 2 and stride >= 1, got {horizon}, {stride}")
        self.horizon, self.stride = horizon, stride
        self.data = np.concatenate([stream.actions, stream.observations[:-1]], axis=1)  # (N, 6)
        self.normalizer = normalizer or LimitsNormalizer.fit(self.data)
        span = (horizon - 1) * stride + 1
        starts = [np.arange(p.start, p.stop - span + 1) for p in goal_region_paths(stream, maze)]
        self.starts = np.concatenate(starts) if starts else np.zeros(0, dtype=int)
        if len(self.starts) == 0:
            raise ValueError(f"no path of {span} steps in the stream for horizon {horizon}, "
                             f"stride {stride}: generate a longer stream")

    def __len__(self) -> int:
        return len(self.starts)

    def batch(self, index: np.ndarray) -> np.ndarray:
        """Windows `index` (B,) at once: (B, horizon, 6) float32, normalised."""
        steps = self.starts[np.asarray(index)][:, None] + self.stride * np.arange(self.horizon)
        return self.normalizer.normalize(self.data[steps]).astype(np.float32)

    def __getitem__(self, k: int) -> dict:
        s = self.starts[k]
        window = self.normalizer.normalize(self.data[s : s + (self.horizon - 1) * self.stride + 1 : self.stride])
        obs = window[:, ACTION_DIM:]
        return {"trajectory": window.astype(np.float32),
                "cond": {0: obs[0].astype(np.float32), self.horizon - 1: obs[-1].astype(np.float32)}}
