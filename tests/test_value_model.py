"""LTLDoG-R's value model: targets, caching, training through the cache, the guide's inputs."""
import numpy as np
import pytest
import torch

from ltldog.data.maze2d import generate
from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.regressor import (
    compute_targets, ensure_regressor, learned_guides, noisy_value_fn, window_subset)
from ltldog.ltl import check, formula_set

UMAZE = maze2d.make("umaze")
PROPS = list(UMAZE.regions)


def test_targets_match_the_exact_checker_in_sign():
    windows = WindowDataset(generate(UMAZE, 6000, seed=1, progress=False), UMAZE, 32, 4)
    formulas = formula_set("Until_1_2_1_1", PROPS, 12, seed=0)
    index = window_subset(windows, 300)
    targets = compute_targets(windows, UMAZE, formulas, index, progress=False)
    assert targets.shape == (len(index), 12)
    xy = windows.normalizer.unnormalize(windows.batch(index))[..., 2:4]
    labels = UMAZE.label(torch.as_tensor(xy)).numpy() > 0
    for k, f in enumerate(formulas):
        exact = check(f, labels, PROPS)
        decided = np.abs(targets[:, k]) > 0.01  # away from the soft boundary
        np.testing.assert_array_equal((targets[decided, k] > 0), exact[decided])


@pytest.mark.parametrize("kind", ["regressor", "classifier"])
def test_ensure_regressor_trains_once_and_feeds_the_guide(kind, tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    profile = get_profile("smoke")
    formulas = formula_set("Until_1_2_1_1", PROPS, 6, seed=0)
    model = ensure_regressor(profile, "umaze", formulas, kind=kind, progress=False)
    (folder,) = (tmp_path / "regressors").iterdir()
    assert (folder / "model.pt").exists() and (folder / "targets.npy").exists()
    stamp = (folder / "model.pt").stat().st_mtime_ns
    again = ensure_regressor(profile, "umaze", formulas, kind=kind, progress=False)
    assert (folder / "model.pt").stat().st_mtime_ns == stamp
    for a, b in zip(model.state_dict().values(), again.state_dict().values()):
        torch.testing.assert_close(a, b)
    rows = [formulas[k % 6] for k in range(10)]
    value = noisy_value_fn(model, rows, PROPS)
    x = torch.randn(10, profile.knots("umaze"), 6, requires_grad=True)
    y = value(x, torch.full((10,), 3))
    (grad,) = torch.autograd.grad(y.sum(), x)
    assert y.shape == (10,) and torch.isfinite(grad).all()
    guide = learned_guides(model, UMAZE, rows)(np.arange(10))
    assert type(guide).__name__ == ("ClassifierGuide" if kind == "classifier" else "RegressorGuide")
