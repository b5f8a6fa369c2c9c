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
# maze's goal under 200 random `Until_1_2_1_1` formulas over the regions p0..p5 (first 160
# for training the regressor, last 40 held out). Each plan is checked (planning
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
device = "cpu"  # where plans are sampled, e.g. "cuda" (untested here: no GPU was lent)
mazes = ["umaze", "medium", "large"]
methods = ["diffuser", "ltldog_s", "ltldog_r", "ltldog_s_recompute"]  # the last: this project's variant
pooling_ablation = False  # True: add LTLDoG-R with a mean-pooled value net (`make table3 POOLING_ABLATION=1`)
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
from ltldog.paths import FIGURES, RESULTS

P = get_profile(profile)
if pooling_ablation and "ltldog_r_meanpool" not in methods:
    methods = methods + ["ltldog_r_meanpool"]

# %% [markdown]
# ## Trials
# Every method plans the same starts (U-Maze: re-drawn outside the proposition corridor, as
# the authors do). Plans, rollouts and checks are cached per maze, method, formula set and
# shard, so an interrupted run resumes and `make table3 SHARDS=n -jn` spreads the formulas
# over n processes, whose shards this notebook then merges.

# %%
shards = range(n_shards) if shard is None else [shard]
trials = pd.concat([maze_trials(P, name, methods, seed=seed, n_trials=n_trials, shard=(k, n_shards), device=device)
                    for name in mazes for k in shards], ignore_index=True)
result = table(trials)
RESULTS.mkdir(exist_ok=True)
suffix = "" if shard is None else f"_shard{shard}of{n_shards}"
result.to_csv(RESULTS / f"table3_{profile}{suffix}.csv", index=False)

# %% [markdown]
# ## The reproduced table
# Mean ± std over groups, percent (reward: summed per episode).

# %%
cell = result.assign(value=result["mean"].map("{:.1f}".format) + " ± " + result["std"].map("{:.1f}".format))
order = ["planning_sat", "rollout_sat", "planning_sat_dtl", "rollout_sat_dtl", "reward", "wall_cross"]
cell.pivot_table(index=["env", "method"], columns=["formulas", "metric"], values="value",
                 aggfunc="first").reindex(columns=order, level=1)

# %% [markdown]
# ## Beside the paper
# The paper's Table III (paper.tex, `table:maze2d_ltl`), planning and rollout satisfaction
# and reward, against ours under the authors' DTL reading.

# %%
PAPER = {  # (env, method, formulas): (planning, rollout, reward)
    ("umaze", "diffuser", "train"): (31.1, 31.0, 33.5), ("umaze", "diffuser", "test"): (33.9, 34.1, 35.6),
    ("umaze", "ltldog_s", "train"): (83.8, 57.6, 31.3), ("umaze", "ltldog_s", "test"): (82.7, 56.6, 32.8),
    ("umaze", "ltldog_r", "train"): (56.3, 51.3, 31.5), ("umaze", "ltldog_r", "test"): (57.7, 52.1, 32.3),
    ("medium", "diffuser", "train"): (15.0, 13.4, 84.8), ("medium", "diffuser", "test"): (11.6, 10.1, 84.8),
    ("medium", "ltldog_s", "train"): (77.9, 31.8, 53.1), ("medium", "ltldog_s", "test"): (68.4, 28.7, 50.5),
    ("medium", "ltldog_r", "train"): (51.8, 39.5, 57.3), ("medium", "ltldog_r", "test"): (43.3, 30.6, 57.7),
    ("large", "diffuser", "train"): (13.5, 12.8, 76.3), ("large", "diffuser", "test"): (11.6, 11.5, 77.8),
    ("large", "ltldog_s", "train"): (73.8, 32.6, 42.3), ("large", "ltldog_s", "test"): (66.6, 24.9, 40.9),
    ("large", "ltldog_r", "train"): (66.9, 47.4, 54.6), ("large", "ltldog_r", "test"): (57.5, 39.0, 54.5),
}
paper = pd.DataFrame([dict(env=e, method=m, formulas=f, metric=metric, paper=v)
                      for (e, m, f), values in PAPER.items()
                      for metric, v in zip(["planning_sat_dtl", "rollout_sat_dtl", "reward"], values)])
compare = result.merge(paper, on=["env", "method", "formulas", "metric"])
compare = compare.assign(ours=compare["mean"].round(1), difference=(compare["mean"] - compare["paper"]).round(1))
compare.pivot_table(index=["env", "method", "formulas"], columns="metric",
                    values=["ours", "paper", "difference"]).round(1)

# %%
fig, axes = plt.subplots(1, len(mazes), figsize=(5 * len(mazes), 3.6), squeeze=False)
for ax, name in zip(axes[0], mazes):
    part = result[(result.env == name) & result.metric.isin(["planning_sat", "rollout_sat", "wall_cross"])]
    part.pivot_table(index="method", columns=["formulas", "metric"], values="mean").reindex(methods).plot.bar(
        ax=ax, legend=ax is axes[0][-1], rot=0)
    ax.set_title(f"{name} ({profile})")
    ax.set_ylabel("% of trials")
axes[0][-1].legend(fontsize=7, bbox_to_anchor=(1.02, 1), loc="upper left")
fig.tight_layout()
FIGURES.mkdir(exist_ok=True)
for ext in ("png", "pdf"):
    fig.savefig(FIGURES / f"table3_{profile}{suffix}.{ext}", dpi=120)

# %% [markdown]
# ## Where we differ from the paper, and why
# At `laptop` (2 groups; results/table3_laptop.csv, from a cold `make table3` on a fresh
# clone) U-Maze comes close to the paper under its DTL reading for Diffuser (28 / 25 against
# 31 / 34, train / held out) and for LTLDoG-R on training formulas (48 against 56; held out
# 35 against 58), while LTLDoG-S reaches 64 / 51 against the paper's 84 / 83; under the exact
# checker LTLDoG-S is at 88 / 84. On Medium and Large, DTL planning satisfaction: Diffuser
# 4-20 against the paper's 12-15 is close, but LTLDoG-S (24-45 against 67-78) and LTLDoG-R
# (16-38 against 43-67) are far below, because the laptop planners there are under-trained:
# even unguided, about half (Medium) and 99% (Large) of their plans cut through walls, so the
# guidance starts from plans that ignore the maze. The project's LTLDoG-S variant (gradient
# recomputed per repeat) reaches 83-93% exact planning satisfaction in every maze; its
# rollouts show the cost of the weak planners too. LTLDoG-R's value net pools its trajectory
# features by mean and max (the profile's `value_pool`; the authors flatten the last feature
# map). The mean-pooled ablation (`pooling_ablation=True`, `make table3 POOLING_ABLATION=1`;
# on Table I's avoidance task it plans at 37.5 against mean+max's 78.0) was within 7 points
# of mean+max under the exact checker in every cell of an earlier run of this table (README):
# on these Until formulas the guided plans cross walls as often either way, and feasibility,
# not the pooling, limits it. The causes, in order of weight:
# - **Scale.** The `laptop` profile trains a smaller U-Net (dim 32, mults 1-2-4) on stride-4
#   plans with 64 diffusion steps for a few thousand steps instead of 125k (README), so
#   its plans are less clean than the authors'; `wall_cross` shows the cost.
# - **Formula sets.** Ours are re-sampled with the same sampler (`Until_1_2_1_1`, 200 over
#   p0..p5, seeded); the authors' exact 200 formulas differ, and the share that is trivial
#   or impossible from a given start differs with them.
# - **Semantics.** The paper's satisfaction uses the authors' DTL evaluator, whose Next pads
#   with true and whose constants are 0; the exact checker can disagree (see the README),
#   so both readings are in the table.
# - **Data.** D4RL's datasets cannot be downloaded; ours are regenerated with D4RL's expert
#   in gymnasium-robotics, so rewards and path statistics differ somewhat.
