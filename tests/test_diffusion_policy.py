"""Diffusion Policy's conditional U-Net: shapes, conditioning, the bound diffusion in the one
reverse loop, the squared-cosine schedule, and a tiny model that overfits demonstration windows."""
import math

import numpy as np
import pytest
import torch

from ltldog.data.pusht import episodes, load_demos
from ltldog.guidance import sample
from ltldog.models.conditional_unet import ConditionalUnet1D
from ltldog.models.diffusion import GaussianDiffusion, noise_schedule

OBS = 20  # 9 block keypoints and the agent position


def tiny(cond_dim: int = 2 * OBS) -> ConditionalUnet1D:
    torch.manual_seed(0)
    return ConditionalUnet1D(action_dim=2, global_cond_dim=cond_dim, down_dims=(16, 32, 64), step_embed_dim=16)


@pytest.mark.parametrize("horizon", [16, 192])
def test_shapes_and_the_horizon_check(horizon):
    net = tiny()
    out = net(torch.randn(3, horizon, 2), torch.tensor([0, 5, 9]), torch.randn(3, 2 * OBS))
    assert out.shape == (3, horizon, 2)
    with pytest.raises(ValueError, match="divisible by 4"):
        net(torch.randn(3, 10, 2), torch.zeros(3, dtype=torch.long), torch.randn(3, 2 * OBS))
    with pytest.raises(ValueError, match="global_cond must be"):
        net(torch.randn(3, horizon, 2), torch.zeros(3, dtype=torch.long), torch.randn(3, OBS))


def test_the_output_depends_on_the_condition_and_the_step_per_batch_element():
    net = tiny().eval()
    x, t, c = torch.randn(2, 16, 2), torch.tensor([3, 3]), torch.randn(2, 2 * OBS)
    base = net(x, t, c)
    other = c.clone()
    other[1] += 1.0
    moved = net(x, t, other)
    torch.testing.assert_close(moved[0], base[0])  # element 0's condition is unchanged
    assert (moved[1] - base[1]).abs().max() > 1e-3
    assert (net(x, torch.tensor([3, 7]), c)[1] - base[1]).abs().max() > 1e-3


def test_the_bound_diffusion_samples_through_the_one_reverse_loop():
    diffusion = GaussianDiffusion(tiny(), knots=16, observation_dim=0, action_dim=2, n_diffusion_steps=10,
                                  prediction="epsilon")
    condition = torch.randn(5, 2 * OBS)
    view = diffusion.bound(condition)
    assert view.model.inner is diffusion.model and diffusion.model.__class__ is ConditionalUnet1D
    assert [p.data_ptr() for p in view.parameters()] == [p.data_ptr() for p in diffusion.parameters()]
    x = sample(view, {}, batch=5, generator=torch.Generator().manual_seed(0))
    assert x.shape == (5, 16, 2) and x.abs().max() <= 1.0 + 1e-6
    again = sample(view, {}, batch=5, generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(x, again)
    with pytest.raises(ValueError, match="needs `batch`"):
        sample(view, {})


def test_the_schedule_is_the_squared_cosine_one_of_diffusion_policy():
    """diffusers' squaredcos_cap_v2: beta_i = min(1 - abar((i + 1) / T) / abar(i / T), 0.999)."""
    T = 100
    abar = lambda u: math.cos((u + 0.008) / 1.008 * math.pi / 2) ** 2  # noqa: E731
    expected = torch.tensor([min(1 - abar((i + 1) / T) / abar(i / T), 0.999) for i in range(T)])
    torch.testing.assert_close(noise_schedule(T)["betas"], expected.float(), rtol=1e-5, atol=1e-6)


def windows(n: int = 4, horizon: int = 16, n_obs: int = 2):
    """`n` demonstration windows: actions scaled to [-1, 1] and the flattened observations
    (keypoints, agent position) of the `n_obs` steps before each window's first action."""
    demos = load_demos()
    episode = episodes(demos)[0]
    obs = np.concatenate([episode["keypoint"].reshape(-1, 18), episode["state"][:, :2]], axis=1) / 256 - 1
    acts = episode["action"] / 256 - 1
    starts = np.linspace(n_obs, len(acts) - horizon, n).astype(int)
    x = np.stack([acts[s:s + horizon] for s in starts])
    cond = np.stack([obs[s - n_obs + 1:s + 1].ravel() for s in starts])
    return torch.tensor(x, dtype=torch.float32), torch.tensor(cond, dtype=torch.float32)


def test_a_tiny_policy_overfits_a_few_demonstration_windows():
    x, cond = windows()
    diffusion = GaussianDiffusion(tiny(), knots=16, observation_dim=0, action_dim=2, n_diffusion_steps=20,
                                  prediction="epsilon")
    view = diffusion.bound(cond)
    probe = lambda: float(np.mean([view.loss(x, {}, torch.Generator().manual_seed(k)).item()  # noqa: E731
                                   for k in range(8)]))
    before = probe()
    opt = torch.optim.Adam(diffusion.parameters(), lr=3e-3)
    gen = torch.Generator().manual_seed(1)
    for _ in range(150):
        loss = view.loss(x, {}, gen)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert probe() < 0.25 * before
