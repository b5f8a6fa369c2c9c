"""LTLDoG-R with the value net's trajectory features pooled by mean (the profile) or by mean
and max side by side (`ltldog_r_meanmax`), U-Maze, laptop: validation sign accuracy by
diffusion step, then planning against Diffuser on the training and held-out formulas.
JSON rows on stdout.

    python benchmarks/value_pooling.py TRIALS [SET ...]    SET: test, train (default both)
"""
import json
import sys
import time

import torch

from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments import regressor as rg
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.ltl_table import formula_sets, maze_trials, table
from ltldog.experiments.profiles import get_profile

P = get_profile("laptop")
maze = maze2d.make("umaze")
out = lambda row: print(json.dumps(row), flush=True)  # noqa: E731
windows = WindowDataset(ensure_dataset(P, "umaze", 0, progress=False), maze, P.knots("umaze"), P.stride)
train_f, test_f = formula_sets(P, maze).values()
steps = [0, 32, 64, 128, 192, 255]
val = rg.window_subset(windows, 500, rg.VALIDATION_PART)
for pool in ("mean", "meanmax"):
    tic = time.perf_counter()
    model = rg.ensure_regressor(P, "umaze", train_f, pool=pool, progress=False)
    saved = rg.saved_regressor(P, "umaze", train_f, pool=pool)
    out({"pool": pool, "build_seconds": round(time.perf_counter() - tic), "threads": torch.get_num_threads(),
         "train_steps_per_s": round(saved["steps_per_second"], 2),
         "parameters": sum(p.numel() for p in model.parameters())})
    for name, fs in (("train", train_f), ("test", test_f)):
        rows = rg.validate(model, windows, maze, fs, val, steps)
        out({"pool": pool, "formulas": name, "sign_accuracy_by_t": {r["t"]: round(100 * r["sign_accuracy"], 1) for r in rows},
             "mse_by_t": {r["t"]: round(r["mse"], 4) for r in rows}})

n_trials = int(sys.argv[1])
for set_name in sys.argv[2:] or ("test", "train"):
    for method in ("diffuser", "ltldog_r", "ltldog_r_meanmax"):
        tic = time.perf_counter()
        trials = maze_trials(P, "umaze", [method], n_trials=n_trials, formulas=(set_name,), progress=False)
        cells = {r.metric: f"{r.mean:.1f} +- {r.std:.1f}" for r in table(trials).itertuples()}
        out({"method": method, "formulas": set_name, "n_plans": len(trials),
             "seconds": round(time.perf_counter() - tic), **cells})
