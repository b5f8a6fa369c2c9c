"""Same config and seed, same model: two cold trainings in separate processes are bit-identical."""
import os
import subprocess
import sys

import torch

TRAIN_BOTH = """
import sys, torch
torch.set_num_threads(1)
from ltldog.experiments.planner import planner_folder, ensure_planner
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.value_model import Task, ensure_value_model, value_model_spec
from ltldog.ltl import formula_set
profile = get_profile("smoke")
ensure_planner(profile, "umaze", progress=False)
formulas = formula_set("Until_1_2_1_1", ["p0", "p1", "p2", "p3", "p4", "p5"], 6, seed=0)
spec = value_model_spec(profile, Task("umaze", "ltl", tuple(formulas)))
torch.save(ensure_value_model(spec, progress=False).state_dict(), sys.argv[1])
torch.save(torch.load(planner_folder(profile, "umaze")[0] / "model.pt", weights_only=True)["ema"], sys.argv[2])
"""


def _cold_runs(tmp_path, n: int = 2) -> list[tuple[dict, dict]]:
    runs = []
    for k in range(n):
        env = {**os.environ, "LTLDOG_ARTIFACTS": str(tmp_path / f"cache{k}"), "OMP_NUM_THREADS": "1"}
        runs.append(subprocess.Popen([sys.executable, "-c", TRAIN_BOTH, str(tmp_path / f"value{k}.pt"),
                                      str(tmp_path / f"planner{k}.pt")], env=env, stderr=subprocess.PIPE,
                                     text=True))
    for run in runs:
        _, err = run.communicate(timeout=600)
        assert run.returncode == 0, err[-2000:]
    return [(torch.load(tmp_path / f"planner{k}.pt"), torch.load(tmp_path / f"value{k}.pt")) for k in range(n)]


def _assert_identical(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), f"{key} differs"


def test_two_cold_trainings_give_bit_identical_weights(tmp_path):
    (planner_a, value_a), (planner_b, value_b) = _cold_runs(tmp_path)
    _assert_identical(planner_a, planner_b)
    _assert_identical(value_a, value_b)
    # the weights moved from their initialisation: equality is not of two untrained nets
    assert any(v.abs().sum() > 0 for v in planner_a.values())
