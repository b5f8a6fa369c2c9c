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
# # Satisfaction against planning horizon (U-Maze)
#
# Paper, Sec. V, "Analysis on horizon" (Fig. `result_maze2d_umaze_ltl_horizon`): planning with
# a longer horizon satisfies more LTLf formulas, because a formula such as "visit p1 before
# the goal" needs a longer path than reaching the goal alone. For each horizon we train a
# Diffuser and an LTLDoG-R regressor on U-Maze through the artifact cache, then plan the
# Table III formula set (train and held-out together) with Diffuser (DM), LTLDoG-S (DoG-S)
# and LTLDoG-R (DoG-R) and report planning and rollout satisfaction (exact checker; the
# authors' DTL reading and the wall-crossing share are in the CSV).

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where plans are sampled, e.g. "cuda" (untested here: no GPU was lent)
horizons = None  # None: the profile's U-Maze horizon times 1/2, 1 and 3/2
methods = ["diffuser", "ltldog_s", "ltldog_r"]
n_trials = None  # trials per formula (= groups); None: the profile's

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import dataclasses

import matplotlib.pyplot as plt
import pandas as pd

from ltldog.experiments.ltl_table import maze_trials, table
from ltldog.experiments.profiles import get_profile
from ltldog.paths import FIGURES, RESULTS

P = get_profile(profile)
base = P.horizon["umaze"]
horizons = horizons or [base // 2, base, base * 3 // 2]

# %% [markdown]
# ## Trials per horizon
# The base horizon shares its model, regressor and trials with Table III.

# %%
frames = []
for horizon in horizons:
    at = dataclasses.replace(P, horizon={**P.horizon, "umaze": horizon})
    trials = maze_trials(at, "umaze", methods, seed=seed, device=device, n_trials=n_trials)
    frames.append(table(trials.assign(formulas="all")).assign(horizon=horizon))
result = pd.concat(frames, ignore_index=True)
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"fig_horizon_{profile}.csv", index=False)
result.pivot_table(index=["method", "horizon"], columns="metric", values="mean").round(1)

# %% [markdown]
# ## The figure
# (a) planning and (b) rollout satisfaction against horizon; bars are ± one std over groups.

# %%
labels = {"diffuser": "DM", "ltldog_s": "DoG-S", "ltldog_r": "DoG-R"}
fig, axes = plt.subplots(1, 2, figsize=(8, 3.2), sharey=True)
for ax, metric, title in zip(axes, ["planning_sat", "rollout_sat"], ["(a) Planning", "(b) Rollout"]):
    for method in methods:
        part = result[(result.method == method) & (result.metric == metric)].sort_values("horizon")
        ax.errorbar(part.horizon, part["mean"], yerr=part["std"], marker="o", capsize=3,
                    label=labels.get(method, method))
    ax.set_xticks(horizons)
    ax.set_xlabel("planning horizon")
    ax.set_title(title)
axes[0].set_ylabel("satisfaction (%)")
axes[1].legend()
fig.suptitle(f"U-Maze, {profile} profile", fontsize=10)
fig.tight_layout()
FIGURES.mkdir(exist_ok=True)
for ext in ("png", "pdf"):
    fig.savefig(FIGURES / f"fig_horizon_{profile}.{ext}", dpi=120)

# %% [markdown]
# ## Reading the figure
# The paper's claim (a longer horizon satisfies more formulas) is what to check; its figure
# has no printed values to compare with. At `laptop` (README) satisfaction grows with the
# horizon for all three methods in planning and in rollout. Two laptop effects sit beside
# it: at H = 128 the plans are too short to go round the U (37% of Diffuser's cross a wall),
# and at H = 384 a plan reaches the goal only after the 300-step episode has ended, so the
# unconstrained reward falls to about 0 although the paths are valid.
