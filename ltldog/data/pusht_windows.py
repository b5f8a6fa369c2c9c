"""Diffusion Policy's training windows over PushT demonstrations.

As diffusion_policy's `SequenceSampler` (reference/official-code.md, PushT): a window is
`horizon` consecutive steps of one episode, padded by repeating the episode's first step
(`n_obs_steps - 1` before it) and last step (`n_action_steps - 1` after it); the policy is
conditioned on the low-dimensional observations (9 block keypoints, agent xy: 20 numbers)
of the window's first `n_obs_steps` steps and predicts all `horizon` actions (absolute agent
targets, pixels). Observations and actions are mapped to [-1, 1] by the data's limits.
Keypoints are recomputed from the stored states (`ltldog.envs.pusht.lowdim_obs`).
"""
from __future__ import annotations

import numpy as np
import torch

from ..envs.pusht import lowdim_obs
from .windows import HELD_OUT, Normalizer

OBS_DIM, ACTION_DIM = 20, 2
PUSHT_FIELDS = {"action": slice(0, ACTION_DIM), "observation": slice(ACTION_DIM, ACTION_DIM + OBS_DIM),
                "agent": slice(ACTION_DIM + 18, ACTION_DIM + OBS_DIM)}


class PolicyWindows:
    """Windows of a loaded replay buffer (`ltldog.data.pusht.load_demos`)."""

    def __init__(self, demos: dict[str, np.ndarray], horizon: int, n_obs_steps: int, n_action_steps: int,
                 normalizer: Normalizer | None = None, first_starts: int | None = None) -> None:
        """`first_starts` (the project's option; None: every start, the authors'): only the
        windows that begin at one of each episode's first `first_starts` starts (the padded
        ones first), the starts an open-loop plan from an episode's first step is asked about."""
        if n_obs_steps < 1 or n_obs_steps > horizon:
            raise ValueError(f"n_obs_steps must lie in [1, horizon={horizon}], got {n_obs_steps}")
        if first_starts is not None and first_starts < 1:
            raise ValueError(f"first_starts must be None or >= 1, got {first_starts}")
        self.horizon, self.n_obs_steps = horizon, n_obs_steps
        self.data = np.concatenate([demos["action"], lowdim_obs(demos["state"])], axis=1)  # (N, 22)
        self.normalizer = normalizer or Normalizer.fit(self.data, PUSHT_FIELDS)
        ends = np.asarray(demos["episode_ends"])
        begins = np.concatenate([[0], ends[:-1]])
        pad_before, pad_after = n_obs_steps - 1, n_action_steps - 1
        last = ends - horizon + pad_after  # each episode's last window start
        if first_starts is not None:
            last = np.minimum(last, begins - pad_before + first_starts - 1)
        rows = [(b, e, s) for b, e, t in zip(begins, ends, last) for s in range(b - pad_before, t + 1)]
        if not rows:
            raise ValueError(f"no episode is long enough for windows of {horizon} steps")
        self.rows = np.array(rows, dtype=np.int64)  # (episode begin, episode end, window start)
        self.episode_of = np.searchsorted(ends, self.rows[:, 0], side="right")

    def __len__(self) -> int:
        return len(self.rows)

    def split(self, held_out: float = HELD_OUT) -> tuple[np.ndarray, np.ndarray]:
        """(training, held-out) window indices: the last `held_out` share of the episodes is held out."""
        n = int(self.episode_of.max()) + 1
        if n < 2:
            raise ValueError("one episode: nothing to hold out")
        cut = min(max(1, int(round((1 - held_out) * n))), n - 1)
        return np.flatnonzero(self.episode_of < cut), np.flatnonzero(self.episode_of >= cut)

    def _steps(self, index: np.ndarray) -> np.ndarray:
        """(B, horizon) data rows of windows `index`, edge-padded within their episode."""
        b, e, s = self.rows[np.asarray(index)].T
        return np.clip(s[:, None] + np.arange(self.horizon), b[:, None], e[:, None] - 1)

    def agent_xy(self, index: np.ndarray) -> np.ndarray:
        """(B, horizon, 2) agent positions (pixels) at the steps of windows `index`."""
        return self.data[self._steps(index)][..., PUSHT_FIELDS["agent"]]

    def action_xy(self, index: np.ndarray) -> np.ndarray:
        """(B, horizon, 2) actions (the agent's target positions, pixels) at the steps of windows `index`."""
        return self.data[self._steps(index)][..., PUSHT_FIELDS["action"]]

    def batch(self, index: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """(actions (B, horizon, 2), condition (B, n_obs_steps * 20)), normalised, float32."""
        steps = self._steps(index)
        window = self.normalizer.normalize(self.data[steps]).astype(np.float32)
        actions = window[..., PUSHT_FIELDS["action"]]
        condition = window[:, :self.n_obs_steps, PUSHT_FIELDS["observation"]].reshape(len(steps), -1)
        return torch.from_numpy(np.ascontiguousarray(actions)), torch.from_numpy(np.ascontiguousarray(condition))
