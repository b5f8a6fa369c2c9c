"""Shipped weights: restored instead of trained when their key matches, never when damaged or
switched off; a shelved shorter training warm-starts a longer one."""
import dataclasses
import shutil

import numpy as np
import pytest
import torch

from ltldog.envs import pusht
from ltldog.experiments import planner as planner_module
from ltldog.experiments import shipped
from ltldog.experiments.configs import SamplingConfig
from ltldog.experiments.maze_planning import random_starts
from ltldog.experiments.planner import ensure_planner, planner_folder
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_policy import ensure_policy, policy_folder

SMOKE = get_profile("smoke")


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    """A smoke U-Maze planner trained in one cache and put on a shelf."""
    root = tmp_path_factory.mktemp("first")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("LTLDOG_ARTIFACTS", str(root / "cache"))
        planner = ensure_planner(SMOKE, "umaze", progress=False)
        folder, _ = planner_folder(SMOKE, "umaze")
        shipped.shelve(folder / "model.pt", root / "shelf", command="test", checks={"reach": 1.0})
    return planner, root


@pytest.fixture
def trained(first, tmp_path, monkeypatch):
    """The shelf copied, and a second cache holding the dataset but no model."""
    planner, root = first
    shelf = shutil.copytree(root / "shelf", tmp_path / "shelf")
    shutil.copytree(root / "cache", tmp_path / "cache", ignore=shutil.ignore_patterns("models", ".locks"))
    monkeypatch.setattr(shipped, "WEIGHTS", shelf)
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "cache"))
    return planner, next(shelf.glob("diffuser-*.pt"))


def no_training(*args, **kwargs):
    raise AssertionError("trained although shipped weights match")


def test_matching_shipped_weights_are_restored_instead_of_trained(trained, monkeypatch):
    original, path = trained
    entry = shipped.manifest()[path.name]
    assert entry["maze"] == "umaze" and entry["kind"] == "diffuser" and entry["checks"] == {"reach": 1.0}
    assert all(v.dtype == torch.float16 for v in torch.load(path, weights_only=True)["ema"].values()
               if v.is_floating_point())
    monkeypatch.setattr(planner_module, "_train_planner", no_training)
    restored = ensure_planner(SMOKE, "umaze", progress=False)
    buffers = {name for name, _ in original.diffusion.named_buffers()}
    for (name, a), b in zip(original.diffusion.state_dict().items(), restored.diffusion.state_dict().values()):
        assert b.dtype == a.dtype, name  # parameters rounded to 16 bits, the schedule exact
        torch.testing.assert_close(b, a if name in buffers else a.half().to(a.dtype), rtol=0, atol=0)
    assert restored.identity == original.identity


def test_damaged_or_switched_off_shipped_weights_are_not_used(trained, monkeypatch):
    _, path = trained
    trainings = []
    monkeypatch.setattr(planner_module, "_train_planner", lambda *a, **k: trainings.append(1) or no_training())
    monkeypatch.setenv("LTLDOG_SHIPPED", "0")
    with pytest.raises(AssertionError):
        ensure_planner(SMOKE, "umaze", progress=False)
    monkeypatch.delenv("LTLDOG_SHIPPED")
    data = bytearray(path.read_bytes())
    data[-10] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.warns(UserWarning, match="do not match"), pytest.raises(AssertionError):
        ensure_planner(SMOKE, "umaze", progress=False)
    assert trainings == [1, 1]


@pytest.mark.parametrize("shelf", ["trainings under way", "shipped weights"])
def test_a_shelved_shorter_training_warm_starts_a_longer_one(trained, monkeypatch, shelf):
    original, path = trained
    on, off = ("TRAINING_STATE", "WEIGHTS") if shelf == "trainings under way" else ("WEIGHTS", "TRAINING_STATE")
    monkeypatch.setattr(shipped, on, path.parent)
    monkeypatch.setattr(shipped, off, path.parent / "none")
    steps = original.identity["train"]["steps"]
    longer = SMOKE.override(planner_train={"steps": {**SMOKE.planner_train.steps, "umaze": steps + 10}})
    ensure_planner(longer, "umaze", progress=False)
    folder, _ = planner_folder(longer, "umaze")
    run = torch.load(folder / "train.pt", weights_only=True)
    assert run["step"] == steps + 10 and len(run["losses"]) == 10  # went on from the shelved step
    assert torch.load(folder / "model.pt", weights_only=True)["warm_start"] == path.name


def test_a_cool_down_of_a_shipped_policy_goes_on_from_it(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "cache"))
    monkeypatch.setattr(shipped, "WEIGHTS", tmp_path / "weights")
    monkeypatch.setattr(shipped, "TRAINING_STATE", tmp_path / "none")
    ensure_policy(SMOKE, "h16", progress=False)
    folder, identity = policy_folder(SMOKE, "h16")
    path = shipped.shelve(folder / "model.pt", tmp_path / "weights", command="test")
    shutil.rmtree(folder)  # only the shipped copy is left to go on from
    steps = identity["train"]["steps"]
    cool = SMOKE.override(policy_train={"steps": {**SMOKE.policy_train.steps, "h16": steps + 10}, "cooldown": 10})
    ensure_policy(cool, "h16", progress=False)
    longer, _ = policy_folder(cool, "h16")
    run = torch.load(longer / "train.pt", weights_only=True)
    assert run["step"] == steps + 10 and len(run["losses"]) == 10
    assert torch.load(longer / "model.pt", weights_only=True)["warm_start"] == path.name


def test_ship_planners_trains_checks_and_shelves(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "cache"))
    monkeypatch.setenv("LTLDOG_SHIPPED", "1")  # ship_planners switches it off; restored after the test
    monkeypatch.setattr(shipped, "WEIGHTS", tmp_path / "weights")
    out = shipped.ship_planners("smoke", ["umaze"], workers=1, command="make planners PROFILE=smoke")
    entry = out["umaze"]
    assert (tmp_path / "weights" / entry["file"]).exists() and entry["command"] == "make planners PROFILE=smoke"
    assert 0 <= entry["checks"]["cross"] <= 100 and entry["checks"]["trained_here"] is True
    assert entry["identity"] == planner_folder(SMOKE, "umaze")[1]
    assert entry["file"] == f"{planner_folder(SMOKE, 'umaze')[0].name}.pt"


def test_ship_planners_keeps_the_provenance_of_a_model_a_study_trained(first, tmp_path, monkeypatch):
    _, root = first  # its cache holds the trained model, its shelf plays the trainings under way
    shutil.copytree(root / "cache", tmp_path / "cache", ignore=shutil.ignore_patterns(".locks"))
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "cache"))
    monkeypatch.setenv("LTLDOG_SHIPPED", "1")
    monkeypatch.setattr(shipped, "WEIGHTS", tmp_path / "weights")
    monkeypatch.setattr(shipped, "TRAINING_STATE", root / "shelf")
    monkeypatch.setattr(planner_module, "_train_planner", no_training)
    entry = shipped.ship_planners("smoke", ["umaze"], workers=1, command="make planners PROFILE=smoke")["umaze"]
    assert entry["command"] == "test" and entry["checks"]["trained_here"] is False
    assert "planner-length study" in entry["note"]


@pytest.mark.parametrize("maze_name", ["umaze", "medium", "large"])
def test_a_fresh_cache_finds_the_shipped_laptop_planners_and_trains_nothing(maze_name, tmp_path, monkeypatch):
    laptop = get_profile("laptop")
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "cache"))
    monkeypatch.setenv("LTLDOG_SHIPPED", "1")
    monkeypatch.setattr(planner_module, "_train_planner", no_training)
    folder, identity = planner_folder(laptop, maze_name)
    assert shipped.shelved(folder.name) is not None, f"no shipped weights for the laptop {maze_name} planner: make planners"
    planner = ensure_planner(laptop, maze_name, progress=False)
    assert planner.identity == identity and planner.knots == laptop.knots(maze_name)
    assert not (tmp_path / "cache" / "minari").exists()  # not even the data set was needed
    plans = dataclasses.replace(planner, sampling=SamplingConfig(sampling_steps=4)).plan(
        random_starts(planner.maze, 2, seed=0), seed=0)  # the 16-bit copy samples finite plans
    assert np.isfinite(plans).all()


def test_ship_policies_trains_scores_and_shelves_and_a_fresh_cache_restores_it(tmp_path, monkeypatch):
    from ltldog.experiments import pusht_policy

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "cache"))
    monkeypatch.setenv("LTLDOG_SHIPPED", "1")  # ship_policies switches it off; restored after the test
    monkeypatch.setattr(shipped, "WEIGHTS", tmp_path / "weights")
    entry = shipped.ship_policies("smoke", ["h192"], workers=1, command="make pusht-policies PROFILE=smoke")["h192"]
    folder, identity = pusht_policy.policy_folder(SMOKE, "h192")
    assert entry["file"] == f"{folder.name}.pt" and entry["identity"] == identity
    assert 0 <= entry["checks"]["score"] <= 1 and entry["checks"]["trained_here"] is True
    original = pusht_policy.ensure_policy(SMOKE, "h192", progress=False)
    monkeypatch.setenv("LTLDOG_SHIPPED", "1")
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "fresh"))
    monkeypatch.setattr(pusht_policy, "train", no_training)
    restored = pusht_policy.ensure_policy(SMOKE, "h192", progress=False)
    for a, b in zip(original.diffusion.parameters(), restored.diffusion.parameters()):
        torch.testing.assert_close(b, a.half().float(), rtol=0, atol=0)
    assert restored.normalizer.state_dict().keys() == original.normalizer.state_dict().keys()


@pytest.mark.parametrize("task", ["h16", "h192"])
def test_a_fresh_cache_finds_the_shipped_laptop_policies_and_trains_nothing(task, tmp_path, monkeypatch):
    from ltldog.experiments import pusht_policy

    laptop = get_profile("laptop")
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "cache"))
    monkeypatch.setenv("LTLDOG_SHIPPED", "1")
    monkeypatch.setattr(pusht_policy, "train", no_training)
    folder, identity = pusht_policy.policy_folder(laptop, task)
    assert shipped.shelved(folder.name) is not None, f"no shipped weights for the laptop {task} policy: make pusht-policies"
    policy = pusht_policy.ensure_policy(laptop, task, progress=False)
    policy.sampling_steps = 4
    history = pusht.lowdim_obs(pusht_policy.start_snapshots([100000])[:, None, [0, 1, 4, 5, 6]].repeat(2, 1))
    assert policy.identity == identity and np.isfinite(policy.act(history, generator=torch.Generator().manual_seed(0))).all()


def _fake_model(folder, steps: int, cooldown: int = 0):
    """A cache `model.pt` holding only what `shipped.shelve` reads."""
    folder.mkdir(parents=True)
    train = {"steps": steps, "batch_size": 8, "lr": 1e-3, **({"cooldown": cooldown} if cooldown else {})}
    torch.save({"config": {"kind": "diffuser", "maze": "umaze", "train": train},
                "ema": {"w": torch.zeros(2)}, "losses": [0.0] * 20}, folder / "model.pt")
    return folder / "model.pt"


def test_a_shelf_keeps_one_length_of_a_training_but_every_cool_down(tmp_path):
    shelf = tmp_path / "shelf"
    for name, steps, cooldown in [("a", 10, 0), ("b", 20, 0), ("c", 30, 10), ("d", 40, 10)]:
        shipped.shelve(_fake_model(tmp_path / name, steps, cooldown), shelf, command="test")
    # the constant-rate run at 20 steps replaced its 10-step length; the two cool-downs (from 20
    # and from 30 constant-rate steps) are different trainings and both stay
    assert sorted(shipped.manifest(shelf)) == ["b.pt", "c.pt", "d.pt"]
    assert sorted(p.name for p in shelf.glob("*.pt")) == ["b.pt", "c.pt", "d.pt"]
