"""Issue-5 measurement on U-Maze at the laptop profile: LTLDoG-R and classifier guidance
against Diffuser on the 160 training and 40 held-out formulas (Until_1_2_1_1 over p0..p5),
the value models' validation by diffusion step, and the timings. JSON rows on stdout.

    OMP_NUM_THREADS=1 python benchmarks/umaze_regressor.py TRIALS METHOD[:SCALE] [...]
    e.g. ... 5 diffuser ltldog_r classifier:20
"""
import dataclasses, json, sys, time
import torch
from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments import regressor as rg
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.ltl_table import formula_sets, maze_trials, table

P = get_profile("laptop"); maze = maze2d.make("umaze")
out = lambda row: print(json.dumps(row), flush=True)  # noqa: E731
windows = WindowDataset(ensure_dataset(P, "umaze", 0, progress=False), maze, P.knots("umaze"), P.stride)
train_f, test_f = formula_sets(P, maze).values()

tic = time.perf_counter()
rg.compute_targets(windows, maze, train_f, rg.window_subset(windows, 5000, rg.TRAIN_PART), progress=False)
out({"bench": "targets", "windows_x_formulas_per_s": round(5000 * len(train_f) / (time.perf_counter() - tic))})

T = P.n_diffusion_steps
STEPS = [0, T // 16, T // 8, T // 4, T // 2, 3 * T // 4, T - 1]
models = {}
for kind in ("regressor", "classifier"):
    tic = time.perf_counter()
    models[kind] = rg.ensure_regressor(P, "umaze", train_f, kind=kind, progress=False)
    saved = rg.saved_regressor(P, "umaze", train_f, kind=kind)
    out({"bench": f"{kind} build", "seconds": round(time.perf_counter() - tic),
         "train_steps_per_s": round(saved["steps_per_second"], 2), "final_loss": round(float(sum(saved["losses"][-200:]) / 200), 4),
         "parameters": sum(p.numel() for p in models[kind].parameters())})
    val = rg.window_subset(windows, 500, rg.VALIDATION_PART)
    for name, fs in (("train", train_f), ("test", test_f)):
        for row in rg.validate(models[kind], windows, maze, fs, val, STEPS):
            out({"bench": f"{kind} validation", "formulas": name, **row})

n_trials = int(sys.argv[1])
for spec in sys.argv[2:]:
    method, _, scale = spec.partition(":")
    profile = P if not scale else dataclasses.replace(P, regressor_guide_scale=float(scale))
    tic = time.perf_counter()
    trials = maze_trials(profile, "umaze", [method], n_trials=n_trials, progress=False)
    seconds = time.perf_counter() - tic
    for row in table(trials).groupby("formulas", sort=False):
        name, part = row
        out({"method": method, "scale": scale or "profile", "formulas": name,
             "n_plans": int((trials.formulas == name).sum()), "threads": torch.get_num_threads(),
             "seconds_plan_and_rollout_both_sets": round(seconds),
             **{r.metric: f"{r.mean:.1f} +- {r.std:.1f}" for r in part.itertuples()}})
