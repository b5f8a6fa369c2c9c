"""Issue-5 measurement on U-Maze at the laptop profile: LTLDoG-R and classifier guidance
against Diffuser on the 160 training and 40 held-out formulas (Until_1_2_1_1 over p0..p5),
the value models' validation by diffusion step, and the timings. JSON rows on stdout.

    OMP_NUM_THREADS=1 python benchmarks/umaze_regressor.py TRIALS METHOD[:SCALE] [...]
    e.g. ... 5 diffuser ltldog_r classifier:20
"""
import json, sys, time
import torch
from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d
from ltldog.experiments import value_model as vm
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.ltl_table import evaluation_formulas, ltl_task, maze_trials, table
from ltldog.experiments.run import Run

P = get_profile("laptop"); maze = maze2d.make("umaze")
out = lambda row: print(json.dumps(row), flush=True)  # noqa: E731
windows = WindowDataset(ensure_dataset(P, "umaze", 0, progress=False), maze, P.knots("umaze"), P.planner.stride)
train_f, test_f = evaluation_formulas(P, maze).values()
train_part, held_part = windows.split()

tic = time.perf_counter()
vm.compute_targets(windows, maze, train_f, vm.window_subset(train_part, 5000), progress=False)
out({"bench": "targets", "windows_x_formulas_per_s": round(5000 * len(train_f) / (time.perf_counter() - tic))})

T = P.planner.n_diffusion_steps
STEPS = [0, T // 16, T // 8, T // 4, T // 2, 3 * T // 4, T - 1]
models = {}
for kind in ("regressor", "classifier"):
    tic = time.perf_counter()
    spec = vm.value_model_spec(P, ltl_task(P, maze), kind)
    models[kind] = vm.ensure_value_model(spec, progress=False)
    saved = vm.saved_value_model(spec)
    out({"bench": f"{kind} build", "seconds": round(time.perf_counter() - tic),
         "train_steps_per_s": round(saved["steps_per_second"], 2), "final_loss": round(float(sum(saved["losses"][-200:]) / 200), 4),
         "parameters": sum(p.numel() for p in models[kind].parameters())})
    val = vm.window_subset(held_part, 500)
    for name, fs in (("train", train_f), ("test", test_f)):
        for row in vm.validate(models[kind], windows, maze, fs, val, STEPS):
            out({"bench": f"{kind} validation", "formulas": name, **row})

n_trials = int(sys.argv[1])
for spec in sys.argv[2:]:
    method, _, scale = spec.partition(":")
    profile = P if not scale else P.override(learned={"scale": float(scale)})
    tic = time.perf_counter()
    trials = maze_trials(Run(profile, progress=False), "umaze", [method], n_trials=n_trials)
    seconds = time.perf_counter() - tic
    for row in table(trials).groupby("formulas", sort=False):
        name, part = row
        out({"method": method, "scale": scale or "profile", "formulas": name,
             "n_plans": int((trials.formulas == name).sum()), "threads": torch.get_num_threads(),
             "seconds_plan_and_rollout_both_sets": round(seconds),
             **{r.metric: f"{r.mean:.1f} +- {r.std:.1f}" for r in part.itertuples()}})
