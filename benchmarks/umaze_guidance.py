"""Issue-4 measurement: Diffuser vs LTLDoG-S variants on U-Maze over the 200-formula
Until_1_2_1_1 set (train and held-out together) at the laptop profile: planning and
rollout satisfaction under both readings, wall crossings, goal reaching, reward, and the
sampling + rollout time. One JSON row per method (mean +- std over the trial groups).

    OMP_NUM_THREADS=2 python benchmarks/umaze_guidance.py TRIALS METHOD[:SCALE] [...]
    e.g. ... 10 diffuser ltldog_s ltldog_s_recompute:20 ltldog_s_dtl
Methods are those of ltldog.experiments.methods.METHODS; SCALE overrides the profile's.
"""
import json, sys, time
import torch
from ltldog.experiments.ltl_table import maze_trials, table
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.run import Run

P = get_profile("laptop")
n_trials = int(sys.argv[1])
for spec in sys.argv[2:]:
    method, _, scale = spec.partition(":")
    profile = P if not scale else P.override(posterior={"scale": float(scale), "scale_recompute": float(scale)},
                                             learned={"scale": float(scale)})
    tic = time.perf_counter()
    trials = maze_trials(Run(profile, progress=False), "umaze", [method], n_trials=n_trials)
    seconds = time.perf_counter() - tic
    rows = table(trials.assign(formulas="all"))
    print(json.dumps({"method": method, "scale": scale or "profile", "n_plans": len(trials),
                      "threads": torch.get_num_threads(), "seconds_plan_and_rollout": round(seconds),
                      **{r.metric: f"{r.mean:.1f} +- {r.std:.1f}" for r in rows.itertuples()}}), flush=True)
