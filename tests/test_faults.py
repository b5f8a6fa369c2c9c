"""Fault injection: every artifact kind truncated, zeroed or deleted, a writer killed, two
builders at once. Each case ends in a clear error or in a rebuild equal to the original."""
import json
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pandas as pd
import pytest
import torch

from ltldog.experiments import artifacts
from ltldog.integrity import DamagedArtifact, DamagedArtifactWarning, digest, record_path, verify
from ltldog.experiments.configs import FormulaSetConfig
from ltldog.experiments.ltl_table import ltl_task, maze_trials
from ltldog.experiments.planner import ensure_planner, load_planner, planner_folder
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.run import Run
from ltldog.experiments.value_model import ensure_value_model, saved_value_model, value_model_folder, value_model_spec
from ltldog.envs import maze2d

TINY = get_profile("smoke").override(data={"steps": {"umaze": 4000, "medium": 4000, "large": 4000}},
                                     evaluation={"formula_set": FormulaSetConfig(n=5)})
FAULTS = ("truncate", "zero", "delete")


def damage(path, fault: str) -> None:
    if fault == "truncate":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif fault == "zero":
        path.write_bytes(bytes(path.stat().st_size))
    else:
        path.unlink()


def equal_states(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.fixture
def store(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    return tmp_path


def value_spec():
    return value_model_spec(TINY, ltl_task(TINY, maze2d.make("umaze")))


def damaged_copies(store) -> list:
    return list((store / "damaged").iterdir()) if (store / "damaged").exists() else []


def rebuilt(fault: str, build):
    """`build()` after a fault: a damaged file is reported with a warning and moved aside."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = build()
    reports = [w for w in caught if issubclass(w.category, DamagedArtifactWarning) or "damaged" in str(w.message)]
    if fault != "delete":
        assert reports and "moved to" in str(reports[0].message), [str(w.message) for w in caught]
    return out


@pytest.mark.parametrize("fault", FAULTS)
def test_a_damaged_dataset_is_rebuilt_equal(store, fault):
    first = artifacts.ensure_dataset(TINY, "umaze", progress=False)
    data = next(artifacts.dataset_folder(TINY, "umaze").rglob("*.hdf5"))
    damage(data, fault)
    # a file of the folder deleted is a damaged folder too: reported, moved aside
    again = rebuilt("any", lambda: artifacts.ensure_dataset(TINY, "umaze", progress=False))
    np.testing.assert_array_equal(again.observations, first.observations)
    assert len(damaged_copies(store)) == 1
    np.testing.assert_array_equal(artifacts.ensure_dataset(TINY, "umaze", progress=False).actions, first.actions)


@pytest.fixture
def planner(store):
    """(folder, config, EMA weights) of the tiny planner, built."""
    ensure_planner(TINY, "umaze", progress=False)
    folder, config = planner_folder(TINY, "umaze")
    return folder, config, torch.load(folder / "model.pt", weights_only=True)["ema"]


@pytest.mark.parametrize("fault", FAULTS)
def test_a_damaged_planner_is_refused_when_read_and_rebuilt_when_ensured(planner, fault):
    folder, config, original = planner
    damage(folder / "model.pt", fault)
    with pytest.raises(DamagedArtifact, match=r"model\.pt.*rebuild it with: python -m ltldog.experiments.build "
                                              r"planner:umaze --profile smoke"):
        load_planner(folder / "model.pt", identity=config,
                     rebuild="python -m ltldog.experiments.build planner:umaze --profile smoke")
    rebuilt(fault, lambda: ensure_planner(TINY, "umaze", progress=False))
    assert equal_states(torch.load(folder / "model.pt", weights_only=True)["ema"], original)


@pytest.mark.parametrize("fault", FAULTS)
def test_a_damaged_training_checkpoint_restarts_the_run_and_blocks_no_other_config(planner, fault):
    folder, _, original = planner
    damage(folder / "train.pt", fault)
    (folder / "model.pt").unlink()
    longer = TINY.override(planner_train={"steps": {**TINY.planner_train.steps, "umaze": 30}})
    # a sibling config, which would go on from this shorter run, finds it damaged and trains anew
    rebuilt(fault, lambda: ensure_planner(longer, "umaze", progress=False))
    assert (planner_folder(longer, "umaze")[0] / "model.pt").exists()
    ensure_planner(TINY, "umaze", progress=False)
    assert equal_states(torch.load(folder / "model.pt", weights_only=True)["ema"], original)


@pytest.mark.parametrize("fault", FAULTS)
def test_damaged_value_targets_and_value_model_are_rebuilt_equal(store, fault):
    ensure_value_model(value_spec(), progress=False)
    folder, _ = value_model_folder(value_spec())
    original = torch.load(folder / "model.pt", weights_only=True)["ema"]
    (targets,) = (store / "value_targets").glob("*.npy")
    values = np.load(targets)
    damage(targets, fault)
    damage(folder / "model.pt", fault)
    with pytest.raises(DamagedArtifact, match=r"regressor:umaze:meanmax --profile smoke"):
        saved_value_model(value_spec())
    for name in ("model.pt", "train.pt"):  # retrain from scratch: the targets are read again
        (folder / name).unlink(missing_ok=True)
    rebuilt(fault, lambda: ensure_value_model(value_spec(), progress=False))
    np.testing.assert_array_equal(np.load(targets), values)
    assert equal_states(torch.load(folder / "model.pt", weights_only=True)["ema"], original)


def _trials():
    return maze_trials(Run(TINY, progress=False), "umaze", ["diffuser"], formula_sets=("train",), n_trials=1)


@pytest.mark.parametrize("fault", FAULTS + ("rows",))
def test_damaged_trials_are_recomputed_equal(store, fault):
    first = _trials()
    (path,) = (store / "trials").glob("*.csv")
    if fault == "rows":  # cut short, its record rewritten to match: the row count catches it
        lines = path.read_text().splitlines(keepends=True)
        path.write_text("".join(lines[:-2]))
        record_path(path).write_text(json.dumps(digest(path)))
    else:
        damage(path, fault)
    again = rebuilt(fault, _trials)
    pd.testing.assert_frame_equal(again, first)


def test_an_artifact_without_its_record_is_not_trusted(planner):
    folder, _, _ = planner
    record_path(folder / "model.pt").unlink()  # a write killed between record and rename, or an old file
    with pytest.raises(DamagedArtifact, match="no integrity record"):
        verify(folder / "model.pt")
    rebuilt("truncate", lambda: ensure_planner(TINY, "umaze", progress=False))
    verify(folder / "model.pt")


SLOW_TRAIN = """
import torch
torch.set_num_threads(1)
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile
p = get_profile("smoke").override(data={"steps": {"umaze": 4000, "medium": 4000, "large": 4000}},
                                  planner_train={"steps": {"umaze": 400, "medium": 20, "large": 20},
                                                 "checkpoint_every": 5})
ensure_planner(p, "umaze", progress=False)
"""


def _spawn(store) -> subprocess.Popen:
    env = {**os.environ, "LTLDOG_ARTIFACTS": str(store), "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-c", SLOW_TRAIN], env=env, stderr=subprocess.PIPE, text=True)


def test_a_killed_writer_leaves_a_run_that_resumes_to_the_same_model(store, tmp_path_factory):
    slow = TINY.override(planner_train={"steps": {**TINY.planner_train.steps, "umaze": 400}, "checkpoint_every": 5})
    folder, _ = planner_folder(slow, "umaze")
    writer = _spawn(store)
    deadline = time.time() + 300
    while not (folder / "train.pt").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    writer.send_signal(signal.SIGKILL)  # wherever it is: training, or inside a checkpoint write
    writer.communicate(timeout=30)
    assert not (folder / "model.pt").exists(), "the writer finished before it was killed"
    clean = tmp_path_factory.mktemp("clean")
    resume, reference = _spawn(store), _spawn(clean)  # both at one thread: bit-identical is expected
    for run in (resume, reference):
        _, err = run.communicate(timeout=300)
        assert run.returncode == 0, err[-2000:]
    resumed = torch.load(folder / "model.pt", weights_only=True)
    whole = torch.load(next((clean / "models").iterdir()) / "model.pt", weights_only=True)
    assert resumed["losses"] == whole["losses"] and equal_states(resumed["ema"], whole["ema"])


def test_two_builders_at_once_both_succeed_with_one_sound_model(store):
    builders = [_spawn(store) for _ in range(2)]
    for b in builders:
        _, err = b.communicate(timeout=300)
        assert b.returncode == 0, err[-2000:]
    slow = TINY.override(planner_train={"steps": {**TINY.planner_train.steps, "umaze": 400}, "checkpoint_every": 5})
    folder, config = planner_folder(slow, "umaze")
    state = torch.load(folder / "model.pt", weights_only=True)
    assert len(state["losses"]) == 400  # one run of 400 steps, not two interleaved
    assert len(list((store / "models").iterdir())) == 1 and len(list((store / "minari" / "ltldog").iterdir())) == 1
    verify(folder / "model.pt")
    load_planner(folder / "model.pt", identity=config)
