"""Training: determinism, resume after interruption, refusal of a mismatched checkpoint."""
import numpy as np
import pytest
import torch

from ltldog.data.maze2d import generate
from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments.artifacts import ArtifactMismatch
from ltldog.integrity import verified_file
from ltldog.experiments.configs import TrainConfig
from ltldog.experiments.planner import ensure_planner, load_planner
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.train import diffusion_loss, shorter_run, train, window_batches
from ltldog.models.diffusion import GaussianDiffusion
from ltldog.models.temporal import TemporalUnet


@pytest.fixture(scope="module")
def dataset():
    maze = maze2d.make("umaze")
    return WindowDataset(generate(maze, 5000, seed=0, progress=False), maze, knots=16, stride=2)


def batches(dataset):
    return window_batches(dataset, dataset.split()[0])


def run(dataset, config, path, **kwargs):
    return train(fresh(), batches(dataset), diffusion_loss, config, path, seed=0, progress=False, **kwargs)


def fresh():
    torch.manual_seed(0)
    net = TemporalUnet(transition_dim=6, dim=8, dim_mults=(1, 2))
    return GaussianDiffusion(net, knots=16, observation_dim=4, action_dim=2, n_diffusion_steps=10)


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
    found = shorter_run([tmp_path / "other", tmp_path / "short", tmp_path / "none"], CONFIG, 0)
    assert found == tmp_path / "short" / "train.pt"
    assert shorter_run([tmp_path / "short"], TrainConfig(**{**vars(CONFIG), "steps": 12}), 0) is None  # longer
    assert shorter_run([tmp_path / "short"], CONFIG, 1) is None  # another seed
    longer = run(dataset, CONFIG, tmp_path / "long" / "train.pt", extend=found)
    assert longer["losses"] == whole["losses"]
    for key in whole["ema"]:
        torch.testing.assert_close(longer["ema"][key], whole["ema"][key])
    with pytest.raises(ArtifactMismatch, match="shorter run"):
        run(dataset, CONFIG, tmp_path / "x" / "train.pt", extend=tmp_path / "other" / "train.pt")


def test_a_checkpoint_of_another_config_is_refused(dataset, tmp_path):
    run(dataset, CONFIG, tmp_path / "c.pt")
    with pytest.raises(ArtifactMismatch, match="batch_size"):
        run(dataset, TrainConfig(**{**vars(CONFIG), "batch_size": 4}), tmp_path / "c.pt")


def test_ensure_planner_trains_once_and_refuses_a_mismatch(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    profile = get_profile("smoke")
    planner = ensure_planner(profile, "umaze", progress=False)
    assert planner.knots == profile.knots("umaze") and not planner.diffusion.training
    (model_pt,) = (tmp_path / "models").glob("*/model.pt")
    stamp = model_pt.stat().st_mtime_ns
    ensure_planner(profile, "umaze", progress=False)
    assert model_pt.stat().st_mtime_ns == stamp  # reused, not retrained
    stored = torch.load(model_pt, weights_only=True)["config"]
    wrong = {**stored, "planner": {**stored["planner"], "dim": 16}}
    with pytest.raises(ArtifactMismatch, match="'dim': 8.*'dim': 16"):
        load_planner(model_pt, identity=wrong)


def test_training_logs_a_held_out_loss_that_does_not_change_the_run(dataset, tmp_path):
    held = window_batches(dataset, dataset.split()[1])
    plain = run(dataset, CONFIG, tmp_path / "a.pt")
    logged = run(dataset, TrainConfig(**{**vars(CONFIG), "eval_every": 8}), tmp_path / "b.pt", held_out=held)
    assert [s for s, _ in logged["held_out_losses"]] == [8, 16, 24] and plain["held_out_losses"] == []
    assert all(np.isfinite(v) for _, v in logged["held_out_losses"])
    assert logged["losses"] == plain["losses"]  # its own generators: training is untouched


def test_compile_is_asked_for_by_argument_or_environment(monkeypatch):
    from ltldog.experiments.train import compile_requested

    monkeypatch.delenv("LTLDOG_COMPILE", raising=False)
    assert not compile_requested()
    monkeypatch.setenv("LTLDOG_COMPILE", "1")
    assert compile_requested() and not compile_requested(False)
    monkeypatch.setenv("LTLDOG_COMPILE", "0")
    assert not compile_requested() and compile_requested(True)


def test_a_planner_with_map_features_trains_and_loads_with_them(tmp_path, monkeypatch):
    from ltldog.models.map_features import MapFeatures

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    profile = get_profile("smoke").override(planner={"map_features": True})
    planner = ensure_planner(profile, "umaze", progress=False)
    assert isinstance(planner.diffusion.model, MapFeatures)
    again = ensure_planner(profile, "umaze", progress=False)  # from the cache
    assert isinstance(again.diffusion.model, MapFeatures)
    starts = np.array([[-1.0, -1.0, 0.0, 0.0], [1.0, -1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(planner.plan(starts, seed=0), again.plan(starts, seed=0))


def test_a_cooldown_falls_to_zero_and_starts_with_the_constant_rate_run():
    from ltldog.experiments.train import lr_at, run_meta, starts

    cool = TrainConfig(steps=100, batch_size=8, lr=1e-3, warmup=10, cooldown=40)
    rates = [lr_at(s, cool) for s in range(100)]
    assert rates[0] == pytest.approx(1e-4) and rates[30:61] == [1e-3] * 31
    assert rates[60] == pytest.approx(1e-3) and rates[80] == pytest.approx(5e-4) and rates[99] == pytest.approx(2.5e-5)
    assert all(a >= b for a, b in zip(rates[60:], rates[61:]))
    constant = run_meta(TrainConfig(steps=60, batch_size=8, lr=1e-3, warmup=10), 0)
    assert starts(constant, 60, run_meta(cool, 0), 100)       # stops where the rate begins to fall
    assert not starts(constant, 61, run_meta(cool, 0), 100)   # a step into the cool-down: not a start
    shorter_cool = run_meta(TrainConfig(steps=80, batch_size=8, lr=1e-3, warmup=10, cooldown=40), 0)
    assert not starts(shorter_cool, 80, run_meta(cool, 0), 100)  # its rate fell earlier
    assert starts(constant, 40, run_meta(TrainConfig(steps=60, batch_size=8, lr=1e-3, warmup=10), 0), 60)


def test_bf16_on_a_cpu_without_bf16_instructions_warns_once_asked():
    from ltldog.experiments.train import cpu_has_bf16, warn_slow_bf16

    plain = "processor\t: 0\nflags\t\t: fpu sse2 avx2 avx512f\n"
    native = "processor\t: 0\nflags\t\t: fpu avx2 avx512f avx512_bf16\n"
    assert cpu_has_bf16(plain) is False and cpu_has_bf16(native) is True
    assert cpu_has_bf16("model name : something without flags") is None
    with pytest.warns(RuntimeWarning, match="bf16"):
        assert warn_slow_bf16(TrainConfig(steps=1, batch_size=1, bf16=True), plain)
    assert not warn_slow_bf16(TrainConfig(steps=1, batch_size=1, bf16=True), native)
    assert not warn_slow_bf16(TrainConfig(steps=1, batch_size=1, bf16=False), plain)
