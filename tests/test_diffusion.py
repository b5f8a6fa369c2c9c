"""Temporal U-Net, DDPM maths, the reverse loop, LTLDoG-S and resumable training."""
import numpy as np
import pytest
import torch

from ltldog.guidance import PosteriorGuide, best_of, sample, timesteps
from ltldog.models.diffusion import GaussianDiffusion, apply_conditioning
from ltldog.models.temporal import TemporalUnet


def tiny(horizon=16, T=10, seed=0):
    torch.manual_seed(seed)
    net = TemporalUnet(transition_dim=6, dim=8, dim_mults=(1, 2))
    return GaussianDiffusion(net, knots=horizon, observation_dim=4, action_dim=2, n_diffusion_steps=T)


def test_unet_shapes_and_the_authors_size():
    net = TemporalUnet(transition_dim=6, dim=32, dim_mults=(1, 4, 8))
    assert net(torch.randn(2, 256, 6), torch.tensor([0, 255])).shape == (2, 256, 6)
    assert sum(p.numel() for p in net.parameters()) == 3_682_118  # Diffuser's Maze2d U-Net
    with pytest.raises(ValueError, match="divisible by 4"):
        net(torch.randn(1, 30, 6), torch.tensor([0]))


def test_schedule_buffers_follow_the_module():
    d = tiny()
    assert {"betas", "alphas_cumprod", "sqrt_alphas_cumprod"} <= set(dict(d.named_buffers()))
    assert d.alphas_cumprod.dtype == torch.float32
    assert torch.all(d.alphas_cumprod[1:] < d.alphas_cumprod[:-1])


def test_step_is_the_ddpm_posterior_for_consecutive_steps():
    d = tiny(T=20)
    x_t, x0 = torch.randn(3, 16, 6), torch.randn(3, 16, 6).clamp(-1, 1)
    t = 7
    ab, ab_prev, beta = d.alphas_cumprod[t], d.alphas_cumprod[t - 1], d.betas[t]
    mean = (beta * ab_prev.sqrt() / (1 - ab)) * x0 + ((1 - ab_prev) * (1 - beta).sqrt() / (1 - ab)) * x_t
    var = beta * (1 - ab_prev) / (1 - ab)
    z = torch.randn(x_t.shape, generator=torch.Generator().manual_seed(5))
    got = d.step(x_t, x0, t, t - 1, generator=torch.Generator().manual_seed(5))
    torch.testing.assert_close(got, mean + var.sqrt() * z, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(d.step(x_t, x0, t, -1), x0)  # the clean end is x0 itself


def test_timesteps():
    assert timesteps(5) == [4, 3, 2, 1, 0]
    assert timesteps(64, 8) == [63, 54, 45, 36, 27, 18, 9, 0]
    with pytest.raises(ValueError):
        timesteps(10, 0)


def cond_for(batch, horizon, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {0: torch.rand(batch, 4, generator=g) * 2 - 1,
            horizon - 1: torch.rand(batch, 4, generator=g) * 2 - 1}


@pytest.mark.parametrize("n_steps, eta", [(None, 1.0), (4, 1.0), (4, 0.0)])
def test_sampling_holds_start_and_goal_exactly(n_steps, eta):
    d = tiny()
    cond = cond_for(5, 16)
    plans = sample(d, cond, sampling_steps=n_steps, eta=eta, generator=torch.Generator().manual_seed(1))
    assert plans.shape == (5, 16, 6)
    assert torch.equal(plans[:, 0, 2:], cond[0]) and torch.equal(plans[:, 15, 2:], cond[15])
    again = sample(d, cond, sampling_steps=n_steps, eta=eta, generator=torch.Generator().manual_seed(1))
    assert torch.equal(plans, again)


def toy_value(x0, rows=None):
    """Reach x >= 0.95 at some step (soft max over time): an LTLf 'F p' by hand."""
    return torch.logsumexp((x0[:, :, 2] - 0.95) / 1e-2, dim=1) * 1e-2


def test_posterior_guide_raises_the_value_on_a_toy_problem():
    d = tiny(T=10)
    cond = {0: torch.full((32, 4), -0.5), 15: torch.full((32, 4), -0.5)}
    plain = sample(d, cond, generator=torch.Generator().manual_seed(3))
    guide = PosteriorGuide(toy_value, scale=0.5, n_guide_steps=10, t_stopgrad=0)
    guided = sample(d, cond, guide, generator=torch.Generator().manual_seed(3))
    assert (toy_value(plain) > 0).sum() <= 8
    assert (toy_value(guided) > 0).sum() >= (toy_value(plain) > 0).sum() + 16
    assert toy_value(guided).mean() > toy_value(plain).mean()
    assert torch.equal(guided[:, 0, 2:], cond[0]) and torch.equal(guided[:, 15, 2:], cond[15])


def test_posterior_guide_leaves_satisfied_plans_alone():
    d = tiny(T=6)
    cond = {0: torch.zeros(4, 4), 15: torch.zeros(4, 4)}
    always_true = lambda x0, rows: torch.ones(x0.shape[0])  # noqa: E731
    g = torch.Generator().manual_seed(0)
    plain = sample(d, cond, generator=torch.Generator().manual_seed(0))
    guided = sample(d, cond, PosteriorGuide(always_true, t_stopgrad=0), generator=g)
    assert torch.equal(plain, guided)


@pytest.mark.parametrize("recompute", [False, True])
def test_posterior_guide_runs_no_pass_that_nothing_reads(recompute):
    """Per guided step on a value that never turns positive: the first check, the gradient, and a
    check (and, recomputed, a gradient) between repeats, none after the last."""
    d = tiny(T=4)
    cond = {0: torch.zeros(3, 4), 15: torch.zeros(3, 4)}
    calls = []
    never = lambda x0, rows: calls.append(torch.is_grad_enabled()) or x0[:, :, 2].mean(1) - 10  # noqa: E731
    sample(d, cond, PosteriorGuide(never, n_guide_steps=3, t_stopgrad=0, recompute=recompute),
           generator=torch.Generator().manual_seed(0))
    per_step = [False, True, False, False] + ([True, True] if recompute else [])
    assert sorted(calls) == sorted(per_step * 4)


def test_a_margin_keeps_guiding_plans_that_satisfy_without_room_to_spare():
    d = tiny(T=6)
    cond = {0: torch.zeros(4, 4), 15: torch.zeros(4, 4)}
    barely = lambda x0, rows: 0.05 + 1e-3 * x0[:, :, 2].mean(1).tanh()  # noqa: E731  (in 0.049 .. 0.051)
    plain = sample(d, cond, generator=torch.Generator().manual_seed(0))
    assert torch.equal(plain, sample(d, cond, PosteriorGuide(barely, t_stopgrad=0), generator=torch.Generator().manual_seed(0)))
    guided = sample(d, cond, PosteriorGuide(barely, t_stopgrad=0, margin=0.1), generator=torch.Generator().manual_seed(0))
    assert not torch.equal(plain, guided)  # 0.05 satisfies, but not by the margin 0.1


def test_apply_conditioning_copies():
    x = torch.zeros(2, 4, 6)
    y = apply_conditioning(x, {0: torch.ones(2, 4)}, action_dim=2)
    assert x.abs().sum() == 0 and y[:, 0, 2:].sum() == 8 and y[:, 0, :2].sum() == 0


def test_refine_raises_failing_values_and_keeps_endpoints():
    from ltldog.guidance import refine

    d = tiny(T=6)
    cond = {0: torch.full((16, 4), -0.5), 15: torch.full((16, 4), -0.5)}
    plans = sample(d, cond, generator=torch.Generator().manual_seed(2))
    out = refine(plans, toy_value, cond, action_dim=2, max_step=0.5, steps=60, lr=0.05)
    before, after = toy_value(plans), toy_value(out)
    assert (after > 0).sum() > (before > 0).sum()
    assert torch.equal(out[before > 0], plans[before > 0])  # satisfied plans untouched
    assert torch.equal(out[:, 0, 2:], cond[0]) and torch.equal(out[:, 15, 2:], cond[15])
    torch.testing.assert_close(out[..., 4:], plans[..., 4:])  # velocities as sampled


class Echo(torch.nn.Module):
    """A denoiser that returns its input: x0(x_t) = x_t, so moving x_t moves the plan."""

    def forward(self, x, t):
        return x


def test_regressor_and_classifier_guides_raise_the_value_before_each_step():
    from ltldog.guidance import ClassifierGuide, RegressorGuide

    d = GaussianDiffusion(Echo(), knots=16, observation_dim=4, action_dim=2, n_diffusion_steps=10)
    value = lambda x0: x0[:, 1:-1, 2].mean(1) - 0.3  # noqa: E731 (stay right on average)
    cond = {0: torch.full((32, 4), -0.5), 15: torch.full((32, 4), -0.5)}
    plain = sample(d, cond, generator=torch.Generator().manual_seed(3))
    assert (value(plain) > 0).sum() <= 4
    for guide in (RegressorGuide(lambda x, t, rows: value(x), scale=2.0, t_stopgrad=0),
                  ClassifierGuide(lambda x, t, rows: value(x) / 0.05, scale=2.0, t_stopgrad=0)):
        guided = sample(d, cond, guide, generator=torch.Generator().manual_seed(3))
        assert (value(guided) > 0).sum() >= 24 and value(guided).mean() > value(plain).mean()
        assert torch.equal(guided[:, 0, 2:], cond[0]) and torch.equal(guided[:, 15, 2:], cond[15])


@pytest.mark.parametrize("margin", [0.0, 0.3])
def test_regressor_guide_on_active_rows_matches_the_full_batch_loop(margin):
    """Dropping rows once predicted above the margin is exact: the authors' loop (every row in
    every pass, inactive rows masked; margin 0) gives the same x_t."""
    from ltldog.guidance import RegressorGuide
    from ltldog.models.diffusion import apply_conditioning

    d = GaussianDiffusion(Echo(), knots=16, observation_dim=4, action_dim=2, n_diffusion_steps=10)
    weight = torch.randn(16, 6, generator=torch.Generator().manual_seed(0))
    value = lambda x, t, rows: (x * weight).sum((1, 2)) * 0.1 + t * 0.01 - 0.2  # noqa: E731
    cond = {0: torch.randn(12, 4), 15: torch.randn(12, 4)}
    x_t = apply_conditioning(torch.randn(12, 16, 6, generator=torch.Generator().manual_seed(1)), cond, 2)
    guide = RegressorGuide(value, scale=0.05, n_guide_steps=6, t_stopgrad=0, margin=margin)
    fast = guide.before_step(d, x_t, 5, cond)
    full = x_t.clone()
    for _ in range(6):
        x = full.detach().requires_grad_(True)
        prediction = value(x, torch.full((12,), 5), torch.arange(12))
        (grad,) = torch.autograd.grad(prediction.sum(), x)
        active = prediction.detach() <= margin
        if not active.any():
            break
        full = apply_conditioning(full + 0.05 * grad * active[:, None, None], cond, 2)
    torch.testing.assert_close(fast, full)
    assert not torch.equal(fast, x_t)
    if margin:  # a margin keeps guiding rows the paper's rule has stopped: the values end higher
        plain = RegressorGuide(value, scale=0.05, n_guide_steps=6, t_stopgrad=0).before_step(d, x_t, 5, cond)
        steps = torch.full((12,), 5)
        assert (value(fast, steps, None) >= value(plain, steps, None) - 1e-6).all()
        assert (value(fast, steps, None) > value(plain, steps, None) + 1e-6).any()


def test_posterior_guide_treats_batch_elements_independently():
    d = tiny(T=10).double()  # float64, so batched and single convolutions agree to rounding
    g = torch.Generator().manual_seed(4)
    x_t = torch.randn(6, 16, 6, generator=g, dtype=torch.float64)
    x_s = torch.randn(6, 16, 6, generator=g, dtype=torch.float64)
    cond = {0: torch.full((6, 4), -0.5, dtype=torch.float64),
            15: torch.full((6, 4), -0.5, dtype=torch.float64)}
    guide = PosteriorGuide(toy_value, scale=0.5, t_stopgrad=0, recompute=True)
    with torch.no_grad():
        batched = guide.after_step(d, x_t, x_s, 5, 4, cond)
        single = torch.cat([guide.after_step(d, x_t[i:i + 1], x_s[i:i + 1], 5, 4,
                                             {k: v[i:i + 1] for k, v in cond.items()})
                            for i in range(6)])
    torch.testing.assert_close(batched, single, rtol=1e-9, atol=1e-9)
    assert not torch.equal(batched, x_s)


@pytest.mark.parametrize("prediction", ["x0", "epsilon", "v"])
def test_a_perfect_network_recovers_x0_under_each_parameterization(prediction):
    """A network that outputs the true target of its parameterization gives back x0 exactly."""
    g = torch.Generator().manual_seed(0)
    x0 = torch.rand(3, 16, 6, generator=g) * 2 - 1
    noise = torch.randn(3, 16, 6, generator=g)
    t = torch.tensor([0, 4, 9])

    class Oracle(torch.nn.Module):
        def forward(self, x, t_):
            a = d.sqrt_alphas_cumprod[t_][:, None, None]
            b = d.sqrt_one_minus_alphas_cumprod[t_][:, None, None]
            return {"x0": x0, "epsilon": noise, "v": a * noise - b * x0}[prediction]

    d = GaussianDiffusion(Oracle(), knots=16, observation_dim=4, action_dim=2, n_diffusion_steps=10,
                          prediction=prediction)
    x_t = d.q_sample(x0, t, noise)
    torch.testing.assert_close(d.predict_x0(x_t, t), x0, atol=1e-3, rtol=0)
    assert d.loss(x0, {}, generator=torch.Generator().manual_seed(0)) >= 0
    with pytest.raises(ValueError, match="prediction"):
        GaussianDiffusion(Oracle(), knots=16, observation_dim=4, action_dim=2, n_diffusion_steps=10, prediction="y")


def test_map_features_read_the_walls_around_a_position():
    """A knot at a cell centre sees exactly its 3 x 3 neighbourhood of the maze map (outside
    the map counts as wall) and a zero in-cell offset; the planner with them plans."""
    from ltldog.data.windows import MAZE2D_FIELDS, Normalizer
    from ltldog.envs import maze2d
    from ltldog.models.map_features import MapFeatures

    maze = maze2d.make("umaze")
    low, high = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    features = MapFeatures(torch.nn.Identity(), maze.map, MAZE2D_FIELDS["position"], low, high)
    normalizer = Normalizer(np.r_[-1, -1, low, -1, -1], np.r_[1, 1, high, 1, 1], MAZE2D_FIELDS)
    for cell in [(1, 1), (2, 1), (3, 3)]:
        xy = maze.cell_to_xy(*cell)
        x = torch.tensor(normalizer.normalize(np.r_[0, 0, xy, 0, 0]), dtype=torch.float32)[None, None]
        out = features.features(x)[0, 0]
        padded = np.pad(maze.map != 0, 1, constant_values=True)
        expected = padded[cell[0]:cell[0] + 3, cell[1]:cell[1] + 3].ravel()
        assert out[:9].numpy().astype(bool).tolist() == expected.tolist(), cell
        torch.testing.assert_close(out[9:], torch.zeros(2), atol=1e-5, rtol=0)


def test_best_of_keeps_each_groups_highest_scored_row():
    samples = np.arange(12).reshape(6, 2)  # two groups of three adjacent rows
    scores = [0.1, 0.9, 0.2, 0.5, 0.5, -1.0]
    np.testing.assert_array_equal(best_of(samples, scores, 3), samples[[1, 3]])  # a tie keeps the first
    picked = best_of(torch.as_tensor(samples), np.asarray(scores), 3)
    assert isinstance(picked, torch.Tensor) and picked.tolist() == samples[[1, 3]].tolist()
    np.testing.assert_array_equal(best_of(samples, scores, 1), samples)
    with pytest.raises(ValueError, match="groups of 4"):
        best_of(samples, scores, 4)


def test_a_learned_guides_margin_keys_trials_only_when_set():
    from ltldog.experiments.configs import LearnedGuidanceConfig, as_data
    assert "margin" not in as_data(LearnedGuidanceConfig())  # the default keeps every existing trial's key
    assert as_data(LearnedGuidanceConfig(margin=0.2))["margin"] == 0.2
