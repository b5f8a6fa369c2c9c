"""SafeDiffuser's RoS filter (`ltldog.guidance.cbf`) and the avoidance task."""
import numpy as np
import pytest
import torch

from ltldog.data.windows import Normalizer
from ltldog.envs import maze2d
from ltldog.guidance import sample
from ltldog.guidance.cbf import CBFGuide, Superellipse, barrier_values, square_barrier
from ltldog.models.diffusion import GaussianDiffusion
from ltldog.models.temporal import TemporalUnet

BLOCK = square_barrier((0.0, 0.0), 0.5)


def test_square_barrier_contains_its_square():
    corners = np.array([[0.5, 0.5], [-0.5, 0.5], [0.5, -0.5]])
    assert np.allclose(barrier_values([BLOCK], corners), 0.0, atol=1e-9)
    assert barrier_values([BLOCK], np.array([[0.0, 0.0]]))[0] == -1.0
    assert (barrier_values([BLOCK], np.array([[0.7, 0.0], [0.0, -0.8]])) > 0).all()


def _guide(barriers):
    return CBFGuide(barriers, Normalizer(np.array([-2.0, -2.0]), np.array([2.0, 2.0])), margin=0.0)


def test_filter_keeps_safe_points_safe_and_leaves_safe_moves_alone():
    rng = np.random.default_rng(0)
    prev = torch.as_tensor(rng.uniform(-2, 2, (4000, 2)))
    prev = prev[torch.as_tensor(barrier_values([BLOCK], prev.numpy()) >= 0)]
    proposal = prev + torch.as_tensor(rng.normal(0, 0.8, prev.shape))
    new = _guide([BLOCK]).filter(prev, proposal)
    assert (barrier_values([BLOCK], new.numpy()) >= -1e-9).all()  # b convex: invariance holds exactly
    b, grad = BLOCK.value_and_grad(prev)
    free = ((grad * (proposal - prev)).sum(-1) + b) >= 0
    assert free.any() and (~free).any()
    torch.testing.assert_close(new[free], proposal[free])
    # a corrected move is the Euclidean projection onto the half-space: active and normal to it
    u, ref = (new - prev)[~free], (proposal - prev)[~free]
    torch.testing.assert_close((grad[~free] * u).sum(-1) + b[~free], torch.zeros(len(u), dtype=u.dtype),
                               atol=1e-9, rtol=0)
    cross = (u - ref)[:, 0] * grad[~free][:, 1] - (u - ref)[:, 1] * grad[~free][:, 0]
    assert cross.abs().max() < 1e-9


def test_guided_samples_keep_every_free_waypoint_outside_the_blocks():
    torch.manual_seed(0)
    net = TemporalUnet(transition_dim=6, dim=8, dim_mults=(1, 2))
    diffusion = GaussianDiffusion(net, knots=16, observation_dim=4, action_dim=2, n_diffusion_steps=10).eval()
    blocks = [square_barrier((0.0, 0.0), 0.4), Superellipse((1.2, -1.2), 0.3)]
    guide = _guide(blocks)
    cond = {0: torch.tensor([[-0.8, -0.8, 0.0, 0.0]] * 64), 15: torch.tensor([[0.8, 0.8, 0.0, 0.0]] * 64)}
    plans = sample(diffusion, cond, guide, generator=torch.Generator().manual_seed(1))
    world = guide._world(plans)[:, 1:-1].detach().numpy()
    unguided = guide._world(sample(diffusion, cond, generator=torch.Generator().manual_seed(1)))[:, 1:-1]
    assert (barrier_values(blocks, unguided.detach().numpy()) < 0).any()  # the test has teeth
    assert (barrier_values(blocks, world) >= -1e-6).all()


def test_avoidance_maze_swaps_in_the_blocks():
    large = maze2d.make("large").avoidance()
    assert list(large.regions) == ["pl", "pm", "pr"]
    with pytest.raises(ValueError, match="no avoidance blocks"):
        maze2d.make("umaze").avoidance()


def test_avoidance_formulas_and_starts():
    from ltldog.experiments.avoid_table import AVOID_FORMULA, avoid_formulas, avoid_starts
    from ltldog.ltl import parse

    formulas = avoid_formulas()
    assert len(set(formulas)) == 7 and parse(AVOID_FORMULA) in formulas
    large = maze2d.make("large").avoidance()
    starts = avoid_starts(large, 300, seed=0)
    assert starts.shape == (300, 4)
    assert not (large.label(starts[:, :2]).numpy() > 0).any()
    np.testing.assert_array_equal(starts, avoid_starts(large, 300, seed=0))


def test_table_groups_by_extra_columns_after_the_tidy_ones():
    import pandas as pd

    from ltldog.experiments.ltl_table import table

    trials = pd.DataFrame({"env": "large", "method": "m", "formulas": "avoid", "controller": ["C1"] * 4 + ["C2"] * 4,
                           "formula": "f", "trial": [0, 0, 1, 1] * 2, "seed": 3, "starts_seed": 5, "noise_seed": 6,
                           "rollout_sat": [True, False, True, True, False, False, True, False]})
    out = table(trials, by=("env", "method", "formulas", "controller"))
    assert list(out.columns) == ["env", "method", "formulas", "metric", "mean", "std", "n_groups", "seed",
                                 "controller"]
    assert (out["seed"] == 3).all()
    c1, c2 = out.set_index("controller")["mean"]["C1"], out.set_index("controller")["mean"]["C2"]
    assert (c1, c2) == (75.0, 25.0)
