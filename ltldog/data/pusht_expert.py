"""A sampling-based MPC expert for PushT that uses copies of the pymunk world as its model.

Per control step it rolls out `n_samples` candidate plans of `horizon` agent targets in a
`BatchWorld` loaded with the real env's exact state and executes the first target of the
cheapest. Findings of reference/pusht-expert-prototype.md it builds on (our own code):
- candidates: the incumbent (the previous best, shifted), Gaussian perturbations of it at a
  few knots interpolated over the horizon with a shrinking sigma per iteration, and in the
  first iteration scripted approach-and-push primitives (go behind a boundary point of the
  T, then push through it by a log-uniform depth of 2-80 px);
- cost on the mean distance of the T's 8 vertices to their goal places, its end and
  minimum over the horizon, a pull towards the T, and a bonus for reaching success
  (coverage > 0.955) within the horizon, so a temporary worsening that ends in success wins;
- stall escape: when the vertex error has not fallen 2% in 15 steps, more pushes, no
  running cost, and sometimes a fresh push as the warm start.
Teleoperation-like data: every target stays within `max_reach` px of the agent (40: about
4 px per substep), and random via-points (region centres or anywhere) interrupt the push at
random times, so the agent's paths cover the workspace and the regions.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ltldog.envs import pusht
from ltldog.envs.pusht_batch import BatchWorld

def _edges() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a, b = pusht.T_OUTLINE, np.roll(pusht.T_OUTLINE, -1, axis=0)
    d = b - a
    length = np.linalg.norm(d, axis=1)
    normal = np.stack([d[:, 1], -d[:, 0]], 1) / length[:, None]
    probe = (a + b) / 2 + 0.5 * normal
    inside = pusht.distance_to_t(np.zeros(3), probe) == 0
    normal[inside] *= -1  # make every normal point out of the T
    return a, d, normal


_EDGE_A, _EDGE_D, _EDGE_N = _edges()
_EDGE_P = np.linalg.norm(_EDGE_D, axis=1) / np.linalg.norm(_EDGE_D, axis=1).sum()


@dataclass(frozen=True)
class ExpertConfig:
    """The expert's search and data-shaping parameters (defaults: the measured ones)."""
    n_samples: int = 32
    horizon: int = 15
    iterations: int = 2
    n_knots: int = 4
    sigmas: tuple[float, ...] = (40.0, 20.0, 8.0)
    n_push: int = 12
    max_reach: float | None = 40.0
    stall_window: int = 15
    via_points: int = 2          # at most this many random detours per episode
    via_region_share: float = 0.5  # share of detours aimed at a region centre
    via_before: int = 80         # detours trigger at a random step below this


class Expert:
    """Receding-horizon controller; `act(snap)` returns the next agent target."""

    def __init__(self, config: ExpertConfig = ExpertConfig(), seed: int = 0):
        self.cfg, self.rng = config, np.random.default_rng(seed)
        self.world = BatchWorld(config.n_samples, max_reach=config.max_reach)
        self.plan: np.ndarray | None = None
        self.errors: list[float] = []
        self.vias = self._draw_vias()

    # -- detours ------------------------------------------------------------------------
    def _draw_vias(self) -> list[tuple[int, np.ndarray]]:
        cfg, rng = self.cfg, self.rng
        vias = []
        for _ in range(rng.integers(0, cfg.via_points + 1)):
            if rng.random() < cfg.via_region_share:
                region = list(pusht.REGIONS.values())[rng.integers(len(pusht.REGIONS))]
                r = region.radius * np.sqrt(rng.random()) * 0.7
                a = rng.uniform(0, 2 * np.pi)
                xy = np.array(region.centre) + r * np.array([np.cos(a), np.sin(a)])
            else:
                xy = rng.uniform(40, 472, size=2)
            vias.append((int(rng.integers(0, cfg.via_before)), xy))
        return sorted(vias, key=lambda v: v[0])

    def _detour(self, t: int, agent: np.ndarray) -> np.ndarray | None:
        while self.vias and t >= self.vias[0][0]:
            target = self.vias[0][1]
            if np.linalg.norm(target - agent) > 8.0:
                return target
            self.vias.pop(0)
            self.plan = None
        return None

    # -- candidates ---------------------------------------------------------------------
    def _push(self, pose: np.ndarray, agent: np.ndarray, m: int) -> np.ndarray:
        """m approach-and-push plans (m, horizon, 2) against random boundary points."""
        rng, H = self.rng, self.cfg.horizon
        edge = rng.choice(len(_EDGE_P), size=m, p=_EDGE_P)
        local = _EDGE_A[edge] + rng.random((m, 1)) * _EDGE_D[edge]
        normal = _EDGE_N[edge]
        depth = np.exp(rng.uniform(np.log(2.0), np.log(80.0), size=(m, 1)))
        jitter = rng.normal(0, 0.3, size=(m, 2))
        points = [local + 60 * normal, local + 22 * normal, local - depth * (normal + jitter)]
        c, s = np.cos(pose[2]), np.sin(pose[2])
        rot = np.array([[c, -s], [s, c]])
        far, near, end = (p @ rot.T + pose[:2] for p in points)
        reach = self.cfg.max_reach or 80.0
        k1 = np.clip(np.ceil(np.linalg.norm(far - agent, axis=1) / reach).astype(int) + 1, 1, H - 3)
        steps = np.arange(H)[None, :, None]
        k1 = k1[:, None, None]
        return np.where(steps < k1, far[:, None], np.where(steps < k1 + 2, near[:, None], end[:, None]))

    def _perturb(self, base: np.ndarray, sigma: float, m: int) -> np.ndarray:
        H, K = self.cfg.horizon, self.cfg.n_knots
        knots = self.rng.normal(0, sigma, size=(m, K, 2))
        at = np.linspace(0, K - 1, H)
        lo = np.floor(at).astype(int).clip(max=K - 2)
        w = (at - lo)[None, :, None]
        noise = knots[:, lo] * (1 - w) + knots[:, lo + 1] * w
        return base[None] + noise

    # -- cost ---------------------------------------------------------------------------
    def _evaluate(self, snap: np.ndarray, plans: np.ndarray, running: bool) -> np.ndarray:
        H = self.cfg.horizon
        world = self.world
        world.load(snap)
        err = np.empty((len(plans), H))
        reach = np.empty((len(plans), H))
        success = np.full(len(plans), np.inf)
        for h in range(H):
            world.step(plans[:, h])
            poses = world.block_poses()
            err[:, h] = pusht.vertex_error(poses)
            reach[:, h] = pusht.distance_to_t(poses, world.agent_xy)
            close = np.flatnonzero((err[:, h] < 8.0) & ~np.isfinite(success))
            if close.size:
                hit = close[pusht.coverage(poses[close]) > 0.955]
                success[hit] = h
        cost = 2.0 * err[:, -1] + err.min(1)
        if running:
            cost += 0.3 * err.mean(1) + 0.1 * reach.mean(1)
        return cost - np.where(np.isfinite(success), 1000.0 - success, 0.0)

    # -- control ------------------------------------------------------------------------
    def act(self, snap: np.ndarray, t: int) -> np.ndarray:
        """The next agent target for the env state `snap` (`pusht.snapshot`) at step t."""
        cfg = self.cfg
        agent, pose = snap[0:2], snap[[4, 5, 6]]
        detour = self._detour(t, agent)
        if detour is not None:
            return self._limit(detour + self.rng.normal(0, 3.0, size=2), agent)
        self.errors.append(float(pusht.vertex_error(pose)))
        w = cfg.stall_window
        stalled = len(self.errors) > w and self.errors[-1] > 0.98 * self.errors[-1 - w]
        if self.plan is None:
            self.plan = self._push(pose, agent, 1)[0]
        elif stalled and self.rng.random() < 0.3:
            self.plan = self._push(pose, agent, 1)[0]
        n_push = min(cfg.n_samples - 1, cfg.n_push * (2 if stalled else 1))
        best = self.plan
        for it in range(cfg.iterations):
            sigma = cfg.sigmas[min(it, len(cfg.sigmas) - 1)]
            plans = np.concatenate([best[None], self._perturb(best, sigma, cfg.n_samples - 1)])
            if it == 0:
                plans[cfg.n_samples - n_push:] = self._push(pose, agent, n_push)
            best = plans[np.argmin(self._evaluate(snap, plans, running=not stalled))]
        self.plan = np.concatenate([best[1:], best[-1:]])
        return self._limit(best[0], agent)

    def _limit(self, target: np.ndarray, agent: np.ndarray) -> np.ndarray:
        target = np.clip(target, 0.0, 512.0)
        if self.cfg.max_reach is None:
            return target
        step = target - agent
        norm = np.linalg.norm(step)
        return agent + step * min(1.0, self.cfg.max_reach / max(norm, 1e-9))


def solve(seed: int, max_steps: int = pusht.MAX_STEPS, *, variant: str = "ltl",
          start: np.ndarray | None = None, config: ExpertConfig = ExpertConfig()) -> dict:
    """Run the expert from the seed's initial state (or `start`) until success or max_steps.

    Returns `states` (T, 5) before each action, `actions` (T, 2), `final_state` (5,) after
    the last, `rewards` (T,) after each action, `coverage` (T,), `n_contacts` (T,), `success` (coverage > 0.95 reached), `seed`.
    """
    env = pusht.make()
    env.reset(seed=seed)
    pusht.set_state(env, pusht.initial_state(seed, variant) if start is None else start)
    expert = Expert(config, seed=seed)
    states, actions, rewards, cover, contacts = [], [], [], [], []
    success = False
    for t in range(max_steps):
        states.append(pusht.observe(env))
        action = expert.act(pusht.snapshot(env), t)
        _, reward, success, _, info = env.step(action)
        actions.append(action)
        rewards.append(reward)
        cover.append(info["coverage"])
        contacts.append(info["n_contacts"])
        if success:
            break
    final = pusht.observe(env)
    env.close()
    return {"states": np.array(states), "final_state": final, "actions": np.array(actions), "rewards": np.array(rewards),
            "coverage": np.array(cover), "n_contacts": np.array(contacts), "success": bool(success),
            "seed": seed}
