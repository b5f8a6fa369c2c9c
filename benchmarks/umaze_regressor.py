"""Issue-5 measurement on U-Maze at the laptop profile: LTLDoG-R and classifier guidance
against Diffuser on the 160 training and 40 held-out formulas (Until_1_2_1_1 over p0..p5),
the value models' validation by diffusion step, and the timings. JSON rows on stdout.

    OMP_NUM_THREADS=1 python benchmarks/umaze_regressor.py TRIALS METHOD:SCALE [...]
    e.g. ... 5 diffuser:0 ltldog_r:50 classifier:50
"""
import json, sys, time
import torch
from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments import maze_planning as mp
from ltldog.experiments import regressor as rg
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.planner import ensure_model
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.trials import group_rows, repeat_trials, trial_metrics
from ltldog.ltl import formula_set, split

P = get_profile("laptop"); maze = maze2d.make("umaze"); props = list(maze.regions)
out = lambda row: print(json.dumps(row), flush=True)  # noqa: E731
diffusion, norm = ensure_model(P, "umaze", 0, progress=False)
windows = WindowDataset(ensure_dataset(P, "umaze", 0, progress=False), maze, P.knots("umaze"), P.stride)
train_f, test_f = split(formula_set("Until_1_2_1_1", props, P.eval_formulas, seed=0))

tic = time.perf_counter()
rg.compute_targets(windows, maze, train_f, rg.window_subset(windows, 5000, rg.TRAIN_PART), progress=False)
out({"bench": "targets", "windows_x_formulas_per_s": round(5000 * len(train_f) / (time.perf_counter() - tic))})

models = {}
for kind in ("regressor", "classifier"):
    tic = time.perf_counter()
    models[kind] = rg.ensure_regressor(P, "umaze", train_f, kind=kind, progress=False)
    out({"bench": f"{kind} build", "seconds": round(time.perf_counter() - tic),
         "parameters": sum(p.numel() for p in models[kind].parameters())})
    val = rg.window_subset(windows, 500, rg.VALIDATION_PART)
    for name, fs in (("train", train_f), ("test", test_f)):
        for row in rg.validate(models[kind], windows, maze, fs, val, [0, 8, 16, 32, 48, 63]):
            out({"bench": f"{kind} validation", "formulas": name, **row})

n_trials = int(sys.argv[1])
for spec in sys.argv[2:]:
    method, scale = spec.split(":")
    for name, fs in (("train", train_f), ("test", test_f)):
        per, group = repeat_trials(fs, n_trials)
        starts = mp.random_starts(maze, len(per), seed=2)
        guide = None if method == "diffuser" else rg.learned_guides(
            models["classifier" if method == "classifier" else "regressor"], maze, per,
            scale=float(scale), n_guide_steps=P.guide_steps, t_stopgrad=P.guide_t_stopgrad)
        tic = time.perf_counter()
        plans = mp.plan(diffusion, norm, maze, starts, guide=guide, seed=0)
        sec = time.perf_counter() - tic
        rows = group_rows(trial_metrics(maze, plans, per, stride=P.stride), group)
        out({"method": method, "scale": float(scale), "formulas": name, "n_plans": len(per),
             "threads": torch.get_num_threads(), "sampling_seconds": round(sec, 1),
             **{r["metric"]: f"{r['mean']:.1f} +- {r['std']:.1f}" for r in rows}})
