import numpy as np
import pytest
import torch

from ltldog.envs import maze2d
from ltldog.experiments.maze_planning import random_starts, upsample_plans, wall_depth
from ltldog.models.diffusion import GaussianDiffusion, apply_conditioning
from ltldog.models.temporal import TemporalUnet
from ltldog.experiments.wall_penalty import WallPenalty

LOW, HIGH = np.array([-4.0, -4.0]), np.array([4.0, 4.0])


def penalty(maze, weight=1.0, subdivisions=4, steps=8):
    abar = torch.linspace(1.0, 0.1, steps)
    return WallPenalty(maze, slice(0, 2), LOW, HIGH, abar, weight, subdivisions)


def normalised(xy: np.ndarray) -> torch.Tensor:
    return torch.as_tensor(2 * (xy - LOW) / (HIGH - LOW) - 1, dtype=torch.float32)


def test_the_deepest_point_is_the_checks_wall_depth():
    maze = maze2d.make("medium")
    rng = np.random.default_rng(0)
    starts = random_starts(maze, 16, seed=0)
    plans = starts[:, None, :2] + np.cumsum(rng.normal(0, 0.6, (16, 6, 2)), axis=1)  # random walks, many through walls
    plans = np.concatenate([starts[:, None, :2], plans], 1)
    pen = penalty(maze, subdivisions=64)
    deepest = pen.depth(upsample_plans(torch.as_tensor(plans, dtype=torch.float32), 64)).clamp(min=0).max(1).values
    reference = wall_depth(maze, plans, spacing=0.01)
    assert (reference > 0.1).sum() >= 4 and (reference == 0).sum() >= 1  # both kinds of plan are there
    np.testing.assert_allclose(deepest.numpy(), reference, atol=0.02)


def test_a_path_in_the_corridors_costs_nothing_and_one_through_a_wall_is_pushed_out():
    maze = maze2d.make("umaze")
    free = np.array([maze.cell_to_xy(i, j) for i, j in maze.free_cells])
    inside = free[None, :4]  # the first free cells, in order: neighbours along a corridor
    pen = penalty(maze)
    t = torch.zeros(1, dtype=torch.long)
    assert pen(normalised(inside), t).item() == 0.0
    wall = np.array([maze.cell_to_xy(i, j) for i, j in zip(*np.nonzero(maze.map))])
    through = np.stack([free[0], wall[len(wall) // 2] + 0.1, free[-1]])[None]
    x = normalised(through).requires_grad_(True)
    before = pen(x, t)
    before.sum().backward()
    assert before.item() > 0
    after = pen(x.detach() - 0.05 * x.grad / x.grad.norm(), t)
    assert after.item() < before.item()


def test_it_weighs_by_abar_and_scales_with_its_weight():
    maze = maze2d.make("umaze")
    wall = np.array([maze.cell_to_xy(i, j) for i, j in zip(*np.nonzero(maze.map))])
    x = normalised(np.stack([wall[3], wall[3]])[None])
    one, ten = penalty(maze), penalty(maze, weight=10.0)
    early, late = torch.tensor([0]), torch.tensor([7])
    assert ten(x, early).item() == pytest.approx(10 * one(x, early).item())
    assert one(x, late).item() == pytest.approx(0.1 * one(x, early).item(), rel=1e-4)
    with pytest.raises(ValueError, match="weight >= 0"):
        penalty(maze, weight=-1.0)


def test_the_diffusion_loss_adds_the_penalty_on_its_own_x0_estimate():
    torch.manual_seed(0)
    net = TemporalUnet(transition_dim=6, dim=8, dim_mults=(1, 2))
    diffusion = GaussianDiffusion(net, knots=8, observation_dim=4, action_dim=2, n_diffusion_steps=8, prediction="v")
    x0 = torch.rand(4, 8, 6) * 2 - 1
    cond = {0: x0[:, 0, 2:]}
    seen = []

    def probe(estimate, t):
        seen.append((estimate.detach(), t))
        return torch.ones(len(t))

    plain = diffusion.loss(x0, cond, torch.Generator().manual_seed(1))
    with_probe = diffusion.loss(x0, cond, torch.Generator().manual_seed(1), penalty=probe)
    assert with_probe.item() == pytest.approx(plain.item() + 1.0)
    estimate, t = seen[0]
    gen = torch.Generator().manual_seed(1)  # the loss's own draws, again
    t_again = torch.randint(0, 8, (4,), generator=gen)
    noise = torch.randn(x0.shape, generator=gen)
    x_t = apply_conditioning(diffusion.q_sample(x0, t_again, noise), cond, 2)
    assert torch.equal(t, t_again)
    with torch.no_grad():
        torch.testing.assert_close(estimate, diffusion.x0_of(net(x_t, t), x_t, t))
