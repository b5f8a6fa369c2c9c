"""Loading trained weights: parameters from the weights, buffers (the noise schedule) the
network's own, so a float16 copy samples as its float32 original."""
import pytest
import torch

from ltldog.guidance import sample
from ltldog.models.diffusion import GaussianDiffusion
from ltldog.models.loading import load_weights
from ltldog.models.temporal import TemporalUnet


def diffusion(steps: int = 256) -> GaussianDiffusion:
    torch.manual_seed(0)
    net = TemporalUnet(transition_dim=6, dim=8, dim_mults=(1, 2))
    return GaussianDiffusion(net, knots=8, observation_dim=4, action_dim=2, n_diffusion_steps=steps, prediction="v")


def test_a_half_precision_copy_keeps_the_exact_schedule_and_samples_finite_plans():
    trained, fresh = diffusion(), diffusion()
    half = {k: v.half() if v.is_floating_point() else v for k, v in trained.state_dict().items()}
    assert half["alphas_cumprod"][0] == 1.0  # what float16 does to the schedule
    load_weights(fresh, {k: v.float() if v.is_floating_point() else v for k, v in half.items()})
    assert torch.equal(fresh.alphas_cumprod, trained.alphas_cumprod)
    name = next(n for n, _ in fresh.named_parameters())
    assert torch.equal(fresh.state_dict()[name], half[name].float())
    cond = {0: torch.zeros(2, 4), 7: torch.ones(2, 4) * 0.5}
    x = sample(fresh, cond, sampling_steps=8, generator=torch.Generator().manual_seed(0))
    assert torch.isfinite(x).all()


def test_weights_of_another_schedule_are_refused_by_name():
    with pytest.raises(ValueError, match="alphas_cumprod|betas"):
        load_weights(diffusion(256), diffusion(64).state_dict())
