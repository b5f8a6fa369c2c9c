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
# # Table III: performance on different LTLf formulas in Maze2d
#
# Paper, Sec. V ("Can LTLDoG satisfy static and temporal constraints, and generalize to
# novel LTLf formulae?"): Diffuser, LTLDoG-S and LTLDoG-R plan from random starts to the
# maze's goal under the authors' 200 `Until_1_2_1_1` formulas over the regions p0..p5 (their
# file, shipped in ltldog/data/assets/formulas; first 160 for training the regressor, last 40
# held out, as theirs; `formula_set.source = "sampler"` draws a seeded set instead). Each plan is checked (planning
# satisfaction), rolled out with the low-level controller C1 and the rollout checked again
# (rollout satisfaction); the unconstrained reward is D4RL's sparse reward summed over the
# episode. Each group holds one trial of every formula; cells are mean ± std over groups.
#
# Satisfaction is reported under two readings: the exact LTLf checker (`planning_sat`,
# `rollout_sat`) and the authors' DTL evaluator (`*_dtl`, value > 0), which is what the paper's
# numbers used. `wall_cross` (not in the paper) is the share of plans whose path enters a
# wall: satisfaction bought with infeasible plans is not a result.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where plans are sampled, e.g. "cuda"
mazes = ["umaze", "medium", "large"]
methods = ["diffuser", "ltldog_s", "ltldog_r", "ltldog_s_recompute"]  # the last: this project's variant
pooling_ablation = False  # True: add LTLDoG-R with a mean-pooled value net (`make table3 POOLING_ABLATION=1`)
closed_loop = False  # True: add LTLDoG-S on C1's tracked execution, open and closed loop (`make table3 CLOSED_LOOP=1`)
closed_loop_mazes = ["umaze", "medium", "large"]  # where (they replan with a planner trained on several plan lengths)
n_trials = None  # trials per formula (= the groups of the table); None: the profile's
n_shards = 1  # formulas split into n shards (k, k + n, ...), each cached on its own
shard = None  # None: every shard (cached ones are read), then the whole table; k: only shard k

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt
import pandas as pd

from ltldog.experiments.ltl_table import maze_trials, table
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import cells, compare, save_figure
from ltldog.experiments.run import Run
from ltldog.paths import RESULTS

run = Run(get_profile(profile), seed=seed, device=device)
if pooling_ablation and "ltldog_r_meanpool" not in methods:
    methods = methods + ["ltldog_r_meanpool"]

# %% [markdown]
# ## Trials
# Every method plans the same starts with the same noise (U-Maze: starts re-drawn outside the
# proposition corridor, as the authors do); the training and held-out formula sets, and each
# shard, draw their own starts. Plans, rollouts and checks are cached per maze, method, formula
# set and shard, so an interrupted run resumes and `make table3 SHARDS=n -jn` spreads the
# formulas over n processes, whose shards this notebook then merges.

# %%
shards = range(n_shards) if shard is None else [shard]
closed_loop_methods = (["ltldog_s_tracked", "ltldog_s_tracked_replan", "ltldog_s_tracked_select",
                        "ltldog_s_tracked_select_replan"] if closed_loop else [])
trials = pd.concat([maze_trials(run, name, methods + (closed_loop_methods if name in closed_loop_mazes else []),
                                n_trials=n_trials, shard=(k, n_shards))
                    for name in mazes for k in shards], ignore_index=True)
result = table(trials)
RESULTS.mkdir(exist_ok=True)
suffix = "" if shard is None else f"_shard{shard}of{n_shards}"
result.to_csv(RESULTS / f"table3_{profile}{suffix}.csv", index=False)

# %% [markdown]
# ## The reproduced table
# Mean ± std over groups, percent (reward: summed per episode).

# %%
order = ["planning_sat", "rollout_sat", "planning_sat_dtl", "rollout_sat_dtl", "reward", "wall_cross"]
cells(result, ["env", "method"], ["formulas", "metric"], order=order)

# %% [markdown]
# ## Beside the paper
# The paper's Table III (`ltldog/experiments/paper_tables.csv`), planning and rollout
# satisfaction and reward, against ours under the authors' DTL reading.

# %%
compare(result, "III", metrics={"planning_sat": "planning_sat_dtl", "rollout_sat": "rollout_sat_dtl"})

# %%
fig, axes = plt.subplots(1, len(mazes), figsize=(5 * len(mazes), 3.6), squeeze=False)
for ax, name in zip(axes[0], mazes):
    part = result[(result.env == name) & result.metric.isin(["planning_sat", "rollout_sat", "wall_cross"])]
    part.pivot_table(index="method", columns=["formulas", "metric"], values="mean").reindex(
        [m for m in methods + closed_loop_methods if m in set(part.method)]).plot.bar(
        ax=ax, legend=ax is axes[0][-1], rot=0)
    ax.set_title(f"{name} ({profile})")
    ax.set_ylabel("% of trials")
axes[0][-1].legend(fontsize=7, bbox_to_anchor=(1.02, 1), loc="upper left")
fig.tight_layout()
save_figure(fig, f"table3_{profile}{suffix}")

# %% [markdown]
# The cells the discussion below reads, planning satisfaction under both readings and wall crossing:

# %%
cells(result[result.metric.isin(["planning_sat", "planning_sat_dtl", "wall_cross"])], ["env", "method"],
      ["formulas", "metric"])

# %% [markdown]
# ## Where we differ from the paper, and why
# Read the printed cells above against the comparison with the paper. Diffuser's DTL planning
# satisfaction is the baseline every method starts from; LTLDoG-S and LTLDoG-R raise it on
# training and held-out formulas alike; the project's LTLDoG-S variant (gradient recomputed per
# repeat) is the strongest under the exact checker. Where `wall_cross` is high (the `laptop`
# Medium and Large planners), guidance starts from plans that ignore the maze, and the
# satisfaction it buys does not survive the rollout. LTLDoG-R's value net pools its trajectory
# features by mean and max (the profile's `value.pool`; the authors flatten the last feature
# map); `pooling_ablation=True` (`make table3 POOLING_ABLATION=1`) adds the mean-pooled net.
# `closed_loop=True` (`make table3 CLOSED_LOOP=1`, not in the paper) adds LTLDoG-S guiding what
# C1 will execute (`ltldog_s_tracked`: the plan's path rolled through a fitted point-mass model
# of C1's tracking) open loop, and the same closed loop (`ltldog_s_tracked_replan`: replanned at
# the first plan's arrival time with the formula that remains, by the profile's `replan`
# planner); `ltldog_s_tracked_select` and `ltldog_s_tracked_select_replan` sample three such plans
# per start (every replan too) and keep the one whose execution, predicted by the point-mass model
# with the walls, satisfies the formula. Their planning satisfaction reads the knots as every
# row's does, and their rollouts are what they are for (docs/closed-loop.md).
# The causes of the remaining gaps, in order of weight:
# - **Scale.** The `laptop` profile trains a smaller U-Net (dim 32, mults 1-2-4) on stride-4
#   plans, sampled at 64 of 256 diffusion steps, for a few thousand steps instead of 125k (docs/planner.md), so
#   its plans are less clean than the authors'; `wall_cross` shows the cost.
# - **Starts.** The formulas are the authors' own, but the random starts are ours, and the
#   share of formulas that is trivial or impossible from a given start varies with them.
# - **Semantics.** The paper's satisfaction uses the authors' DTL evaluator, whose Next pads
#   with true and whose constants are 0; the exact checker can disagree (see docs/ltl.md),
#   so both readings are in the table.
# - **Data.** D4RL's datasets cannot be downloaded; ours are regenerated with D4RL's expert
#   in gymnasium-robotics, so rewards and path statistics differ somewhat.
