"""LTLDoG-R's value model: targets, caching, training through the cache, the guide's inputs."""
import numpy as np
import pytest
import torch

from ltldog.data.maze2d import generate
from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.configs import LearnedGuidanceConfig, TargetRecipe
from ltldog.experiments.value_model import (
    Task, composed_value_fn, compute_targets, ensure_value_model, learned_guides, noisy_value_fn, validate, value_model_folder,
    value_model_spec, window_subset)
from ltldog.ltl import check, formula_set, parse
from ltldog.ltl.shapes import shape_set

UMAZE = maze2d.make("umaze")
PROPS = list(UMAZE.regions)


def test_window_subsets_are_spread_over_their_part():
    windows = WindowDataset(generate(UMAZE, 6000, seed=1, progress=False), UMAZE, 32, 4)
    train_part, held_part = windows.split()
    train, held = window_subset(train_part, 100), window_subset(held_part, 100)
    assert len(train) == 100 and len(held) == min(100, len(held_part)) and train.max() < held.min()
    assert held.max() == len(windows) - 1 and train.min() == 0


def test_targets_match_the_exact_checker_in_sign():
    windows = WindowDataset(generate(UMAZE, 6000, seed=1, progress=False), UMAZE, 32, 4)
    formulas = formula_set("Until_1_2_1_1", PROPS, 12, seed=0)
    index = window_subset(np.arange(len(windows)), 300)
    targets = compute_targets(windows, UMAZE, formulas, index, progress=False)
    assert targets.shape == (len(index), 12)
    xy = windows.normalizer.unnormalize(windows.batch(index))[..., 2:4]
    labels = UMAZE.label(torch.as_tensor(xy)).numpy() > 0
    for k, f in enumerate(formulas):
        exact = check(f, labels, PROPS)
        decided = np.abs(targets[:, k]) > 0.01  # away from the soft boundary
        np.testing.assert_array_equal((targets[decided, k] > 0), exact[decided])


@pytest.mark.parametrize("kind", ["regressor", "classifier"])
def test_ensure_value_model_trains_once_and_feeds_the_guide(kind, tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    profile = get_profile("smoke")
    formulas = formula_set("Until_1_2_1_1", PROPS, 6, seed=0)
    spec = value_model_spec(profile, Task("umaze", "ltl", tuple(formulas)), kind)
    model = ensure_value_model(spec, progress=False)
    (folder,) = (tmp_path / "value_models").iterdir()
    assert folder == value_model_folder(spec)[0]
    assert (folder / "model.pt").exists() and len(list((tmp_path / "value_targets").glob("*.npy"))) == 1
    held = torch.load(folder / "model.pt", weights_only=True)["held_out_losses"]
    assert [s for s, _ in held] == [10] and np.isfinite(held[0][1])  # smoke: 10 steps, evaluated every 10
    stamp = (folder / "model.pt").stat().st_mtime_ns
    again = ensure_value_model(spec, progress=False)
    assert (folder / "model.pt").stat().st_mtime_ns == stamp
    for a, b in zip(model.state_dict().values(), again.state_dict().values()):
        torch.testing.assert_close(a, b)
    rows = [formulas[k % 6] for k in range(10)]
    value = noisy_value_fn(model, rows, PROPS)
    x = torch.randn(10, profile.knots("umaze"), 6, requires_grad=True)
    y = value(x, torch.full((10,), 3), torch.arange(10))
    (grad,) = torch.autograd.grad(y.sum(), x)
    assert y.shape == (10,) and torch.isfinite(grad).all()
    guide = learned_guides(model, UMAZE, rows, LearnedGuidanceConfig())(np.arange(10))
    windows = WindowDataset(generate(UMAZE, 6000, seed=1, progress=False), UMAZE, profile.knots("umaze"), 4)
    report = validate(model, windows, UMAZE, formulas, window_subset(windows.split()[1], 20), [0, 5])
    assert [r["t"] for r in report] == [0, 5] and all(0 <= r["sign_accuracy"] <= 1 for r in report)
    assert all(0 <= r["balanced_accuracy"] <= 1 or np.isnan(r["balanced_accuracy"]) for r in report)
    assert all(r["n"] == 20 * 6 for r in report) and (("mse" in report[0]) == (kind == "regressor"))
    assert type(guide).__name__ == ("ClassifierGuide" if kind == "classifier" else "RegressorGuide")
    composed = ["G !p0 & F p1", "!p2 U p3", "G (!p1 & !p4)"]
    _composed_reading_is_the_atoms_exactly_combined(model, [parse(f) for f in composed])
    model.net = _Constant(model.net)  # predicts "satisfied" everywhere: balanced accuracy 0.5
    mixed = formulas + shape_set("always_not", PROPS, 6, seed=0)  # mostly false and mostly true
    for row in validate(model, windows, UMAZE, mixed, window_subset(windows.split()[1], 20), [0]):
        assert row["sign_accuracy"] == pytest.approx(row["positive_share"])
        assert 0 < row["positive_share"] < 1 and row["balanced_accuracy"] == pytest.approx(0.5)


def _composed_reading_is_the_atoms_exactly_combined(model, formulas):
    atoms = [parse(a) for a in ("F p0", "F p1", "!p2 U p3", "F p4")]
    x, t = torch.randn(6, 16, 6), torch.tensor([0, 3, 5, 1, 2, 4])
    rows = torch.tensor([0, 1, 2, 2, 1, 0])
    plain = noisy_value_fn(model, atoms, PROPS)
    v = {a: plain(x, t, torch.full((6,), k)) for k, a in enumerate(atoms)}
    expected = torch.stack([torch.minimum(-v[atoms[0]], v[atoms[1]]), v[atoms[2]],
                            torch.minimum(-v[atoms[1]], -v[atoms[3]])])[rows, torch.arange(6)]
    x.requires_grad_(True)
    got = composed_value_fn(model, formulas, PROPS)(x, t, rows)
    torch.testing.assert_close(got, expected)
    (grad,) = torch.autograd.grad(got.sum(), x)
    assert torch.isfinite(grad).all() and grad.abs().sum() > 0


class _Constant(torch.nn.Module):
    def __init__(self, net):
        super().__init__()
        self.formula = net.formula

    def forward(self, x, t, formula_emb):
        return torch.ones(len(x))


def test_a_trained_regressor_guide_raises_the_true_value(tmp_path):
    """Train a small value model on random walks to predict a toy value of the clean walk
    (its mean x between the endpoints, minus 0.3) from the noisy walk, then guide with it a
    sampler whose denoiser returns its input: the true value of the plans rises."""
    from ltldog.experiments.configs import TrainConfig
    from ltldog.experiments.train import train
    from ltldog.experiments.value_model import ValueModel
    from ltldog.guidance import PosteriorGuide, RegressorGuide, sample
    from ltldog.ltl import batch_graphs, parse, vocabulary
    from ltldog.models.diffusion import GaussianDiffusion
    from ltldog.models.regressor import ValueNet

    H, T = 16, 10
    true_value = lambda x: x[:, 1:-1, 2].mean(1) - 0.3  # noqa: E731
    graph = batch_graphs([parse("F p0")], ["p0"])
    torch.manual_seed(0)
    net = ValueNet(transition_dim=6, n_formula_features=len(vocabulary(["p0"])), dim=8, dim_mults=(1, 2))
    model = ValueModel(net, n_diffusion_steps=T)

    def draw(rng, size):
        walk = np.cumsum(rng.normal(0, 0.15, (size, H, 6)), 1) + rng.uniform(-1, 0.6, (size, 1, 6))
        x0 = torch.from_numpy(np.clip(walk, -1, 1).astype(np.float32))
        return x0, {0: x0[:, 0, 2:], H - 1: x0[:, -1, 2:]}, graph, torch.zeros(size, dtype=torch.long), true_value(x0)

    state = train(model, draw, lambda m, b, g: m.loss(b, g),
                  TrainConfig(steps=200, batch_size=64, lr=2e-3, ema_start=10**9, checkpoint_every=10**9),
                  tmp_path / "train.pt", seed=0, progress=False)
    model.load_state_dict(state["model"])
    embedding = net.formula(graph).detach().expand(32, -1)
    diffusion = GaussianDiffusion(Echo(), knots=H, observation_dim=4, action_dim=2, n_diffusion_steps=T)
    cond = {0: torch.full((32, 4), -0.5), H - 1: torch.full((32, 4), -0.5)}
    plain = sample(diffusion, cond, generator=torch.Generator().manual_seed(3))
    guide = RegressorGuide(lambda x, t, rows: model.net(x, t, embedding[rows]), scale=1.0, t_stopgrad=0)
    guided = sample(diffusion, cond, guide, generator=torch.Generator().manual_seed(3))
    assert (true_value(plain) > 0).sum() <= 4
    assert (true_value(guided) > 0).sum() >= (true_value(plain) > 0).sum() + 16
    assert true_value(guided).mean() > true_value(plain).mean()
    # the posterior form (`ltldog_r_posterior`): the same model at t = 0 on the predicted x0
    zero = torch.zeros(32, dtype=torch.long)
    posterior = PosteriorGuide(lambda x0, rows: model.net(x0, zero[rows], embedding[rows]), scale=1.0,
                               n_guide_steps=5, t_stopgrad=0, recompute=True)
    through = sample(diffusion, cond, posterior, generator=torch.Generator().manual_seed(3))
    assert (true_value(through) > 0).sum() >= (true_value(plain) > 0).sum() + 16


class Echo(torch.nn.Module):
    """A denoiser that returns its input, so moving x_t moves the plan."""

    def forward(self, x, t):
        return x


def test_regressor_and_classifier_share_their_targets(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    profile = get_profile("smoke")
    task = Task("umaze", "ltl", tuple(formula_set("Until_1_2_1_1", PROPS, 4, seed=1)))
    ensure_value_model(value_model_spec(profile, task, "regressor"), progress=False)
    (targets,) = (tmp_path / "value_targets").glob("*.npy")
    stamp = targets.stat().st_mtime_ns
    ensure_value_model(value_model_spec(profile, task, "classifier"), progress=False)
    assert [p.name for p in (tmp_path / "value_targets").glob("*.npy")] == [targets.name]
    assert targets.stat().st_mtime_ns == stamp


def test_the_target_recipe_is_in_the_key_and_in_the_computation():
    profile = get_profile("smoke")
    task = Task("umaze", "ltl", tuple(formula_set("Until_1_2_1_1", PROPS, 3, seed=1)))
    warm = profile.override(value={"targets": TargetRecipe(temperature=0.5)})
    a, b = value_model_spec(profile, task), value_model_spec(warm, task)
    assert value_model_folder(a)[0] != value_model_folder(b)[0]
    windows = WindowDataset(generate(UMAZE, 6000, seed=1, progress=False), UMAZE, 16, 4)
    index = np.arange(0, len(windows), 97)
    cold = compute_targets(windows, UMAZE, task.train_formulas, index, a.targets.recipe, progress=False)
    soft = compute_targets(windows, UMAZE, task.train_formulas, index, b.targets.recipe, progress=False)
    assert not np.allclose(cold, soft)


def test_a_model_seed_is_another_training_on_the_same_targets(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    profile = get_profile("smoke")
    task = Task("umaze", "ltl", tuple(formula_set("Until_1_2_1_1", PROPS, 3, seed=1)))
    base, again = value_model_spec(profile, task), value_model_spec(profile.override(value={"model_seed": 1}), task)
    assert "model_seed" not in str(value_model_folder(base)[1])  # the default keeps the existing cache keys
    assert value_model_folder(base)[0] != value_model_folder(again)[0]
    first, second = ensure_value_model(base, progress=False), ensure_value_model(again, progress=False)
    assert len(list((tmp_path / "value_targets").glob("*.npy"))) == 1  # the targets are shared
    weights = [p for p in first.state_dict() if p.endswith("weight")][0]
    assert not torch.equal(first.state_dict()[weights], second.state_dict()[weights])
