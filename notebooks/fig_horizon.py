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
device = "cpu"  # where plans are sampled, e.g. "cuda"
horizons = None  # None: the profile's U-Maze horizon times 1/2, 1 and 3/2
methods = ["diffuser", "ltldog_s", "ltldog_r"]
n_trials = None  # trials per formula (= groups); None: the profile's

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt
import pandas as pd

from ltldog.experiments.ltl_table import maze_trials, table
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import cells, save_figure
from ltldog.experiments.run import Run
from ltldog.paths import RESULTS

P = get_profile(profile)
base = P.planner.horizon_steps["umaze"]
horizons = horizons or [base // 2, base, base * 3 // 2]

# %% [markdown]
# ## Trials per horizon
# The base horizon shares its model, regressor and trials with Table III.

# %%
frames = []
for horizon in horizons:
    at = P.override(planner={"horizon_steps": {**P.planner.horizon_steps, "umaze": horizon}})
    trials = maze_trials(Run(at, seed=seed, device=device), "umaze", methods, n_trials=n_trials)
    frames.append(table(trials.assign(formulas="all")).assign(horizon=horizon))
result = pd.concat(frames, ignore_index=True)
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"fig_horizon_{profile}.csv", index=False)
cells(result, ["method", "horizon"], ["metric"],
      order=["planning_sat", "rollout_sat", "planning_sat_dtl", "rollout_sat_dtl", "reward", "wall_cross"])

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
save_figure(fig, f"fig_horizon_{profile}")

# %% [markdown]
# ## Reading the figure
# The paper's claim (a longer horizon satisfies more formulas) is what to check; its figure
# has no printed values to compare with; the cells above are ours. Two effects sit beside it
# at the short and the long end: plans too short to go round the U cross a wall
# (`wall_cross`), and a plan longer than the 300-step episode reaches the goal only after the
# episode has ended, so the unconstrained reward falls although the paths are valid.
