"""LTLDoG-R with the value net's trajectory features pooled by mean and max side by side (the
profile's `value.pool`, method `ltldog_r`), by mean only (`ltldog_r_meanpool`) or not at all
(the authors' flattened feature map, `ltldog_r_flatten`), laptop
profile, seed-0 models: validation sign accuracy and MSE by diffusion step, then the guided
plans. JSON rows on stdout.

    python benchmarks/value_pooling.py umaze TRIALS [SET ...]   Table III's U-Maze task
                                                                (SET: test, train; default both)
    python benchmarks/value_pooling.py avoid GROUPS [POOL ...]  Table I's Maze2d-Large avoidance
                                                                (POOL: mean, meanmax, flatten;
                                                                default the first two)
"""
import json
import sys
import time

import torch

from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments import value_model as vm
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.avoid_table import avoid_task, avoid_trials
from ltldog.experiments.ltl_table import evaluation_formulas, ltl_task, maze_trials, table
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.run import Run

P = get_profile("laptop")
RUN = Run(P, progress=False)
POOLS = sys.argv[3:] if sys.argv[1] == "avoid" and sys.argv[3:] else ("mean", "meanmax")
STEPS = [0, 32, 64, 128, 192, 255]
out = lambda row: print(json.dumps(row), flush=True)  # noqa: E731


def validation(task: vm.Task, formula_groups: dict) -> None:
    maze, name, regions = task.maze(), task.maze_name, task.regions
    windows = WindowDataset(ensure_dataset(P, name, 0, progress=False), maze, P.knots(name), P.planner.stride)
    val = vm.window_subset(windows.split()[1], 500)
    for pool in POOLS:
        tic = time.perf_counter()
        spec = vm.value_model_spec(P, task, pool=pool)
        model = vm.ensure_value_model(spec, progress=False)
        saved = vm.saved_value_model(spec)
        out({"task": regions, "pool": pool, "build_seconds": round(time.perf_counter() - tic),
             "threads": torch.get_num_threads(), "train_steps_per_s": round(saved["steps_per_second"], 2),
             "parameters": sum(p.numel() for p in model.parameters())})
        for set_name, fs in formula_groups.items():
            rows = vm.validate(model, windows, maze, fs, val, STEPS)
            out({"task": regions, "pool": pool, "formulas": set_name, "positive_share": round(100 * rows[0]["positive_share"], 1),
                 "sign_accuracy_by_t": {r["t"]: round(100 * r["sign_accuracy"], 1) for r in rows},
                 "mse_by_t": {r["t"]: round(r["mse"], 4) for r in rows}})


def cells(tidy) -> dict:
    return {f"{r.metric}{'_' + r.controller if 'controller' in tidy else ''}": f"{r.mean:.1f} +- {r.std:.1f}"
            for r in tidy.itertuples()}


task = sys.argv[1]
if task == "umaze":
    umaze = maze2d.make("umaze")
    train_f, test_f = evaluation_formulas(P, umaze).values()
    validation(ltl_task(P, umaze), {"train": train_f, "test": test_f})
    for set_name in sys.argv[3:] or ("test", "train"):
        for method in ("diffuser", "ltldog_r_meanpool", "ltldog_r"):
            tic = time.perf_counter()
            trials = maze_trials(RUN, "umaze", [method], n_trials=int(sys.argv[2]), formula_sets=(set_name,))
            out({"method": method, "formulas": set_name, "n_plans": len(trials),
                 "seconds": round(time.perf_counter() - tic), **cells(table(trials))})
elif task == "avoid":
    validation(avoid_task(), {"train": list(avoid_task().train_formulas)})
    methods = {"mean": "ltldog_r_meanpool", "meanmax": "ltldog_r", "flatten": "ltldog_r_flatten"}
    for method in ("diffuser", *(methods[pool] for pool in POOLS)):
        tic = time.perf_counter()
        trials = avoid_trials(RUN, [method], n_groups=int(sys.argv[2]), group_size=100)
        out({"method": method, "n_groups": int(sys.argv[2]), "seconds": round(time.perf_counter() - tic),
             **cells(table(trials, by=("env", "method", "formulas", "controller")))})
else:
    raise SystemExit(f"unknown task {task!r}: umaze or avoid")
