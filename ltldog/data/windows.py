"""Goal-conditioned training windows over a Maze2d stream, and the limits normaliser.

As Diffuser/LTLDoG prepare D4RL maze2d (clear-nus/ltldog maze2d/diffuser/datasets;
reference/official-code.md §2): the stream is cut into paths wherever the agent leaves the
D4RL goal region (within 0.5 of the fixed goal at t, not at t+1: `maze2d_set_terminals`);
a window is H consecutive steps (optionally every `stride`-th step) of
[action (2), observation (4)] inside one path, normalised per column to [-1, 1] by the
dataset's limits; it is conditioned on its first and last observation.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
import torch

from ..envs.maze2d import D4RL_SUCCESS_RADIUS, Maze
from .maze2d import Stream

ACTION_DIM, OBS_DIM = 2, 4
HELD_OUT = 0.1  # the share of a stream's paths whose windows no model trains on
TRANSITION_DIM = ACTION_DIM + OBS_DIM
# The columns of a Maze2d transition [action (2), observation (x, y, vx, vy)].
MAZE2D_FIELDS = {"action": slice(0, ACTION_DIM), "observation": slice(ACTION_DIM, TRANSITION_DIM),
                 "position": slice(ACTION_DIM, ACTION_DIM + 2), "velocity": slice(ACTION_DIM + 2, TRANSITION_DIM)}


def padded_length(knots: int, multiple: int, full: int) -> int:
    """The plan length a plan of `knots` knots is padded to (its goal held after it): the next
    multiple of `multiple` (the U-Net's downsampling), at least two multiples, at most `full`."""
    if not 2 <= knots <= full or full % multiple:
        raise ValueError(f"cannot pad {knots} knots into plans of at most {full} in multiples of {multiple}")
    return min(full, max(2 * multiple, -(-knots // multiple) * multiple))


def endpoint_conditions(x0, action_dim: int = ACTION_DIM) -> dict:
    """Inpainting targets of windows x0 (B, H, transition): their first and last observation."""
    return {0: x0[:, 0, action_dim:], x0.shape[1] - 1: x0[:, -1, action_dim:]}


@dataclass(frozen=True)
class Normalizer:
    """Per-column affine map of [low, high] onto [-1, 1], with named column groups (`fields`).

    `normalizer["position"]` is the map of those columns alone. `normalize` and `unnormalize`
    take numpy arrays or torch tensors (differentiably, in the tensor's dtype and device);
    `unnormalize` clips to [-1, 1] first, as Diffuser does, unless `clip=False`.
    """

    low: np.ndarray
    high: np.ndarray
    fields: Mapping[str, slice] = field(default_factory=dict)

    @classmethod
    def fit(cls, x: np.ndarray, fields: Mapping[str, slice] | None = None) -> "Normalizer":
        x = np.asarray(x, dtype=float).reshape(-1, np.shape(x)[-1])
        low, high = x.min(0), x.max(0)
        return cls(low, np.where(high > low, high, low + 1.0), dict(fields or {}))

    def __getitem__(self, name: str) -> "Normalizer":
        if name not in self.fields:
            raise KeyError(f"normaliser has no field {name!r}; it has {sorted(self.fields)}")
        cols = self.fields[name]
        return Normalizer(self.low[cols], self.high[cols])

    def _bounds(self, x):
        if isinstance(x, torch.Tensor):
            return (torch.as_tensor(self.low, dtype=x.dtype, device=x.device),
                    torch.as_tensor(self.high, dtype=x.dtype, device=x.device))
        return self.low, self.high

    def normalize(self, x):
        low, high = self._bounds(x)
        return 2.0 * (x - low) / (high - low) - 1.0

    def unnormalize(self, y, *, clip: bool = True):
        low, high = self._bounds(y)
        if clip:
            y = y.clamp(-1.0, 1.0) if isinstance(y, torch.Tensor) else np.clip(y, -1.0, 1.0)
        return (y + 1.0) / 2.0 * (high - low) + low

    def state_dict(self) -> dict:
        return {"low": self.low.tolist(), "high": self.high.tolist(),
                "fields": {k: [s.start, s.stop] for k, s in self.fields.items()}}

    @classmethod
    def from_state_dict(cls, d: dict) -> "Normalizer":
        return cls(np.asarray(d["low"], dtype=float), np.asarray(d["high"], dtype=float),
                   {k: slice(*v) for k, v in d.get("fields", {}).items()})


STREAM_JUMP = 0.5  # a step moving the point farther than this (world units) joins two streams


def goal_region_paths(stream: Stream, maze: Maze) -> list[slice]:
    """Step slices ending where the agent leaves D4RL's goal region (`maze2d_set_terminals`)
    or where one stream ends and the next begins (`maze2d.concat_streams`)."""
    xy = stream.observations[:-1, :2]
    inside = np.linalg.norm(xy - maze.goal_xy, axis=1) <= D4RL_SUCCESS_RADIUS
    jumps = np.linalg.norm(np.diff(xy, axis=0), axis=1) > STREAM_JUMP
    leaves = np.flatnonzero((inside[:-1] & ~inside[1:]) | jumps) + 1
    bounds = np.r_[0, leaves, len(stream)]
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


class WindowDataset:
    """Windows of `knots` steps (every `stride`-th) within goal-region paths.

    item k: {"trajectory": (knots, 6) float32 normalised [action, observation],
             "cond": {0: (4,) first observation, knots - 1: (4,) last}} (normalised).
    `path_of[k]` is the path window k lies in (paths are numbered in stream order).
    """

    def __init__(self, stream: Stream, maze: Maze, knots: int, stride: int = 1,
                 normalizer: Normalizer | None = None) -> None:
        if knots < 2 or stride < 1:
            raise ValueError(f"need knots >= 2 and stride >= 1, got {knots}, {stride}")
        self.knots, self.stride = knots, stride
        self.data = np.concatenate([stream.actions, stream.observations[:-1]], axis=1)  # (N, 6)
        self.normalizer = normalizer or Normalizer.fit(self.data, MAZE2D_FIELDS)
        span = (knots - 1) * stride + 1
        starts = [np.arange(p.start, p.stop - span + 1) for p in goal_region_paths(stream, maze)]
        self.starts = np.concatenate(starts) if starts else np.zeros(0, dtype=int)
        self.path_of = np.concatenate([np.full(len(s), k) for k, s in enumerate(starts)]) if starts else self.starts
        if len(self.starts) == 0:
            raise ValueError(f"no path of {span} steps in the stream for {knots} knots at "
                             f"stride {stride}: generate a longer stream")

    def __len__(self) -> int:
        return len(self.starts)

    def split(self, held_out: float = HELD_OUT) -> tuple[np.ndarray, np.ndarray]:
        """(training, held-out) window indices: the windows of the last `held_out` share of
        the paths are held out, so no held-out window shares a step with a training one."""
        if not 0 < held_out < 1:
            raise ValueError(f"held_out must lie in (0, 1), got {held_out}")
        n_paths = int(self.path_of[-1]) + 1
        if n_paths < 2:
            raise ValueError("the stream has one usable path: nothing to hold out; generate a longer stream")
        cut = min(max(1, int(round((1 - held_out) * n_paths))), n_paths - 1)
        train, test = np.flatnonzero(self.path_of < cut), np.flatnonzero(self.path_of >= cut)
        return train, test

    def batch(self, index: np.ndarray) -> np.ndarray:
        """Windows `index` (B,) at once: (B, knots, 6) float32, normalised."""
        steps = self.starts[np.asarray(index)][:, None] + self.stride * np.arange(self.knots)
        return self.normalizer.normalize(self.data[steps]).astype(np.float32)

    def __getitem__(self, k: int) -> dict:
        window = self.batch(np.array([k]))[0]
        obs = window[:, ACTION_DIM:]
        return {"trajectory": window, "cond": {0: obs[0], self.knots - 1: obs[-1]}}
