# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Planner check: does the Diffuser plan well, and does LTLDoG-S steer it?
#
# Two checks behind Tables I and III (paper Sec. V). (1) Unguided Diffuser plans from random
# D4RL starts to the fixed goal should end at the goal and stay out of the walls.
# (2) On U-Maze, over the authors' 200 `Until_1_2_1_1` formulas with 10 trials each, LTLDoG-S (Alg. 1,
# the authors' guidance settings) should satisfy far more formulas than Diffuser; the paper
# reports planning satisfaction 83.8% vs 31.1% on training formulas (Table III), measured
# with the authors' DTL reading. We report both readings and the share of plans that cross a
# wall: satisfaction bought with infeasible plans is not a result.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
n_trials = None  # None: the profile's trials per formula

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ltldog.envs import maze2d
from ltldog.experiments import maze_planning as mp
from ltldog.experiments import seeds
from ltldog.experiments.ltl_table import maze_trials
from ltldog.experiments.ltl_table import table as table_rows
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import save_figure
from ltldog.experiments.run import Run
from ltldog.experiments.trials import group_rows, trial_metrics
from ltldog.paths import RESULTS

run = Run(get_profile(profile), seed=seed)
sizes = run.profile.evaluation
n_starts, n_formulas, n_trials = sizes.starts, sizes.formula_set.n, n_trials or sizes.trials
rows = []

# %% [markdown]
# ## 1. Unguided plans on every maze

# %%
for name in maze2d.NAMES:
    planner = run.planner(name)
    starts = mp.random_starts(planner.maze, n_starts, seed=seeds.stream(seed, "starts", "unguided", name))
    tic = time.perf_counter()
    plans = planner.plan(starts, seed=seeds.stream(seed, "noise", "unguided", name))
    seconds = time.perf_counter() - tic
    metrics = trial_metrics(planner.maze, plans, None, controller=None)
    rows += group_rows(metrics, np.zeros(len(plans)), env=name, method="diffuser", formulas="-", seed=seed)
    print(f"{name}: goal {100 * metrics['goal_reached'].mean():.0f}%, "
          f"wall {100 * metrics['wall_cross'].mean():.0f}%, {seconds:.1f} s")

# %% [markdown]
# ## 2. U-Maze: Diffuser vs LTLDoG-S over the formula set
#
# Beside the faithful LTLDoG-S (the gradient through the denoiser, re-added up to 10 times),
# two of this project's variants: `recompute` (the gradient recomputed before every repeat,
# at the profile's `posterior.scale_recompute`) and `refine` (LTLDoG-S, then 30 Adam steps on
# the positions of the plans that still fail, under a step-length penalty; see
# `ltldog.guidance.refine`). The trials are those of Table III (same cache), train and
# held-out formulas together.

# %%
methods = ["diffuser", "ltldog_s", "ltldog_s_recompute", "ltldog_s_refine"]
tic = time.perf_counter()
trials = maze_trials(run, "umaze", methods, n_trials=n_trials)
print(f"{len(trials)} plans and rollouts in {time.perf_counter() - tic:.0f} s (cached ones are free)")
rows += table_rows(trials.assign(formulas="all")).to_dict("records")

# %%
table = pd.DataFrame(rows)
RESULTS.mkdir(exist_ok=True)
table.to_csv(RESULTS / f"planner_check_{profile}.csv", index=False)
table.pivot_table(index=["env", "method"], columns="metric", values="mean").round(1)

# %%
part = table[(table.formulas == "all") & (table.metric != "reward")]
ax = part.pivot_table(index="method", columns="metric", values="mean").plot.bar(figsize=(7, 3.5))
ax.set_ylabel("% of plans")
ax.set_title(f"U-Maze, {n_formulas} formulas x {n_trials} trials ({profile})")
plt.tight_layout()
save_figure(ax.figure, f"planner_check_{profile}", formats=("png",))
