"""Many copies of the PushT world in one pymunk space, stepped together (the expert's model).

Each copy is built with gym-pusht's own `add_segment` / `add_circle` / `add_tee`, so its
geometry, masses and damping are the env's; copy k is shifted by k * 1000 px in x, and its
walls keep it apart from the others. The agent's PD law (k_p 100, k_v 20, 10 substeps of
0.01 s) runs in numpy for all copies at once; the agent is kinematic, so only its velocity is
written to pymunk each substep. One `space.step` then advances every copy: rollouts cost
about one pymunk step per substep for the whole batch instead of one env per candidate.
"""
from __future__ import annotations

import numpy as np
import pymunk

from ltldog.envs.pusht import AGENT_RADIUS

K_P, K_V, DT, SUBSTEPS = 100.0, 20.0, 0.01, 10
_SPACING = 1000.0
_WALLS = (((5, 506), (5, 5)), ((5, 5), (506, 5)), ((506, 5), (506, 506)), ((5, 506), (506, 506)))


class BatchWorld:
    """`n` independent PushT worlds. `max_reach`: clip each target to this distance (px)
    from the agent's position at the start of the step, as the expert's executed actions are."""

    def __init__(self, n: int, max_reach: float | None = None):
        from gym_pusht.envs.pusht import PushTEnv

        self.n, self.max_reach = n, max_reach
        self.space = pymunk.Space()
        self.space.gravity = 0, 0
        self.space.damping = 0.0  # gym-pusht's default (`damping=None` -> 0.0)
        self.offset = np.stack([np.arange(n) * _SPACING, np.zeros(n)], 1)
        self.agents, self.blocks = [], []
        for k in range(n):
            dx = float(self.offset[k, 0])
            self.space.add(*[PushTEnv.add_segment(self.space, (a[0] + dx, a[1]), (b[0] + dx, b[1]), 2)
                             for a, b in _WALLS])
            self.agents.append(PushTEnv.add_circle(self.space, (256 + dx, 400), AGENT_RADIUS))
            self.blocks.append(PushTEnv.add_tee(self.space, (256 + dx, 300), 0)[0])
        self.agent_xy = np.zeros((n, 2))
        self.agent_v = np.zeros((n, 2))

    def load(self, snap: np.ndarray) -> None:
        """Put every copy in the `ltldog.envs.pusht.snapshot` state `snap` (10,), or one per copy (n, 10)."""
        snap = np.broadcast_to(np.asarray(snap, dtype=np.float64), (self.n, 10))
        self.agent_xy = snap[:, 0:2].copy()
        self.agent_v = snap[:, 2:4].copy()
        for k, (agent, block) in enumerate(zip(self.agents, self.blocks)):
            dx = self.offset[k, 0]
            agent.position = (snap[k, 0] + dx, snap[k, 1])
            agent.velocity = tuple(snap[k, 2:4])
            block.angle = float(snap[k, 6])
            block.position = (snap[k, 4] + dx, snap[k, 5])
            block.velocity = tuple(snap[k, 7:9])
            block.angular_velocity = float(snap[k, 9])
        for body in self.agents + self.blocks:
            self.space.reindex_shapes_for_body(body)

    def clip(self, targets: np.ndarray) -> np.ndarray:
        """Targets (n, 2) limited to the workspace and to `max_reach` from each agent."""
        targets = np.clip(targets, 0.0, 512.0)
        if self.max_reach is None:
            return targets
        step = targets - self.agent_xy
        norm = np.linalg.norm(step, axis=1, keepdims=True)
        return self.agent_xy + step * np.minimum(1.0, self.max_reach / np.maximum(norm, 1e-9))

    def step(self, targets: np.ndarray) -> np.ndarray:
        """One control step (0.1 s) towards absolute targets (n, 2); returns the clipped targets."""
        targets = self.clip(targets)
        for _ in range(SUBSTEPS):
            self.agent_v = self.agent_v + (K_P * (targets - self.agent_xy) + K_V * (0.0 - self.agent_v)) * DT
            for agent, v in zip(self.agents, self.agent_v):
                agent.velocity = (float(v[0]), float(v[1]))
            self.space.step(DT)
            self.agent_xy = self.agent_xy + self.agent_v * DT
        return targets

    def block_poses(self) -> np.ndarray:
        """(n, 3) block (x, y, angle), in the env's frame."""
        return np.array([(b.position.x - dx, b.position.y, b.angle)
                         for b, dx in zip(self.blocks, self.offset[:, 0])])
