"""Training: determinism, resume after interruption, refusal of a mismatched checkpoint."""
import pytest
import torch

from ltldog.data.maze2d import generate
from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments.artifacts import ArtifactMismatch
from ltldog.integrity import verified_file
from ltldog.experiments.planner import ensure_model, load_model
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.train import TrainConfig, diffusion_loss, shorter_run, train, window_batches
from ltldog.models.diffusion import GaussianDiffusion
from ltldog.models.temporal import TemporalUnet


@pytest.fixture(scope="module")
def dataset():
    maze = maze2d.make("umaze")
    return WindowDataset(generate(maze, 5000, seed=0, progress=False), maze, horizon=16, stride=2)


def run(dataset, config, path):
    return train(fresh(), window_batches(dataset, 2), diffusion_loss, config, path, progress=False)


def fresh():
    torch.manual_seed(0)
    net = TemporalUnet(transition_dim=6, dim=8, dim_mults=(1, 2))
    return GaussianDiffusion(net, horizon=16, observation_dim=4, action_dim=2, n_timesteps=10)


CONFIG = TrainConfig(steps=24, batch_size=8, ema_every=2, ema_start=6, checkpoint_every=8)


def test_resumed_training_equals_an_uninterrupted_run(dataset, tmp_path):
    whole = run(dataset, CONFIG, tmp_path / "a.pt")
    # interrupted after 16 steps: the checkpoint of step 16 is what a killed run leaves
    run(dataset, TrainConfig(**{**vars(CONFIG), "steps": 16}), tmp_path / "b.pt")
    state = torch.load(tmp_path / "b.pt", weights_only=True)
    state["meta"]["train"]["steps"] = 24  # the same run, asked to go on to the end
    with verified_file(tmp_path / "b.pt") as tmp:
        torch.save(state, tmp)
    resumed = run(dataset, CONFIG, tmp_path / "b.pt")
    assert resumed["step"] == 24 and resumed["losses"] == whole["losses"]
    for key in whole["ema"]:
        torch.testing.assert_close(resumed["ema"][key], whole["ema"][key])


def test_a_longer_run_goes_on_from_a_shorter_one(dataset, tmp_path):
    whole = run(dataset, CONFIG, tmp_path / "whole" / "train.pt")
    short = TrainConfig(**{**vars(CONFIG), "steps": 16})
    run(dataset, short, tmp_path / "short" / "train.pt")
    other = TrainConfig(**{**vars(CONFIG), "steps": 8, "lr": 1e-3})
    run(dataset, other, tmp_path / "other" / "train.pt")
    meta = {"train": vars(CONFIG)}
    found = shorter_run([tmp_path / "other", tmp_path / "short", tmp_path / "none"], meta, 24)
    assert found == tmp_path / "short" / "train.pt"
    assert shorter_run([tmp_path / "short"], meta, 12) is None  # longer than asked
    longer = train(fresh(), window_batches(dataset, 2), diffusion_loss, CONFIG,
                   tmp_path / "long" / "train.pt", progress=False, extend=found)
    assert longer["losses"] == whole["losses"]
    for key in whole["ema"]:
        torch.testing.assert_close(longer["ema"][key], whole["ema"][key])
    with pytest.raises(ArtifactMismatch, match="shorter run"):
        train(fresh(), window_batches(dataset, 2), diffusion_loss, CONFIG, tmp_path / "x" / "train.pt",
              progress=False, extend=tmp_path / "other" / "train.pt")


def test_a_checkpoint_of_another_config_is_refused(dataset, tmp_path):
    run(dataset, CONFIG, tmp_path / "c.pt")
    with pytest.raises(ArtifactMismatch, match="batch_size"):
        run(dataset, TrainConfig(**{**vars(CONFIG), "batch_size": 4}), tmp_path / "c.pt")


def test_ensure_model_trains_once_and_refuses_a_mismatch(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    profile = get_profile("smoke")
    diffusion, normalizer = ensure_model(profile, "umaze", progress=False)
    assert diffusion.horizon == profile.knots("umaze") and not diffusion.training
    (model_pt,) = (tmp_path / "models").glob("*/model.pt")
    stamp = model_pt.stat().st_mtime_ns
    ensure_model(profile, "umaze", progress=False)
    assert model_pt.stat().st_mtime_ns == stamp  # reused, not retrained
    wrong = {**torch.load(model_pt, weights_only=True)["config"], "dim": 16}
    with pytest.raises(ArtifactMismatch, match="dim: 8 -> 16"):
        load_model(model_pt, wrong)


def test_compile_is_asked_for_by_argument_or_environment(monkeypatch):
    from ltldog.experiments.train import compile_requested

    monkeypatch.delenv("LTLDOG_COMPILE", raising=False)
    assert not compile_requested()
    monkeypatch.setenv("LTLDOG_COMPILE", "1")
    assert compile_requested() and not compile_requested(False)
    monkeypatch.setenv("LTLDOG_COMPILE", "0")
    assert not compile_requested() and compile_requested(True)
