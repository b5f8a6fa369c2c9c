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
# # Table I: performance on avoidance tasks in Maze2d
#
# Paper, Sec. V ("Can LTLDoG satisfy static and temporal constraints?"), Table I: in
# Maze2d-Large three unsafe blocks p_L, p_M, p_R must be avoided on the way to the goal.
# Diffuser ignores them; SafeDiffuser (robust-safe CBF filter after every reverse step)
# keeps every planned waypoint out of a superellipse around each block; LTLDoG-S and
# LTLDoG-R guide by the formula `G !(pl | pm | pr)` (the paper writes `G !(pL & pM & pR)`,
# which disjoint blocks satisfy trivially; see the README). Plans are rolled out with
# controller C1; the reward is D4RL's sparse reward summed over the episode, without
# penalty for entering a block. `wall_cross` (not in the paper) is the share of plans whose
# path enters a wall. LTLDoG-R's value model is trained on the 7 avoidance formulas
# `G !(...)` over the non-empty subsets of the blocks, the blocks being its propositions.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where plans are sampled, e.g. "cuda" (untested here: no GPU was lent)
methods = ["diffuser", "safediffuser", "ltldog_s", "ltldog_r", "ltldog_s_recompute", "ltldog_r_meanpool",
           "ltldog_r_flatten"]  # last three: the project's variant, the mean-pooled ablation, the authors' value net
n_groups = None  # groups of trials; None: the profile's
group_size = None  # trials per group; None: the profile's

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt
import pandas as pd

from ltldog.experiments.avoid_table import avoid_trials
from ltldog.experiments.ltl_table import table
from ltldog.experiments.profiles import get_profile
from ltldog.paths import FIGURES, RESULTS

P = get_profile(profile)
n_groups, group_size = n_groups or P.avoid_groups, group_size or P.avoid_group_size

# %% [markdown]
# ## Trials
# Every method plans the same random starts (none inside a block); every plan is rolled
# out with C1 and C2 (Table IX reads the same cached trials).

# %%
trials = avoid_trials(P, methods, n_groups=n_groups, group_size=group_size, seed=seed,
                      device=device)
result = table(trials[trials.controller == "C1"], by=("env", "method", "formulas", "controller"))
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"table1_{profile}.csv", index=False)
cell = result.assign(value=result["mean"].map("{:.1f}".format) + " ± " + result["std"].map("{:.1f}".format))
order = ["planning_sat", "rollout_sat", "reward", "wall_cross", "goal_reached"]
cell.pivot_table(index="method", columns="metric", values="value", aggfunc="first").reindex(
    index=methods, columns=order)

# %% [markdown]
# ## Beside the paper
# Table I of the paper (10 groups of 100 trials), against ours (exact checker; for `G !...`
# the exact and DTL readings agree up to the DTL's strictness at a region's edge).

# %%
PAPER = {"diffuser": (9.5, 11.0, 142.2), "safediffuser": (99.4, 12.3, 135.8),
         "ltldog_s": (99.0, 73.0, 97.3), "ltldog_r": (98.8, 92.0, 127.1)}
paper = pd.DataFrame([dict(method=m, metric=k, paper=v) for m, values in PAPER.items()
                      for k, v in zip(["planning_sat", "rollout_sat", "reward"], values)])
compare = result.merge(paper, on=["method", "metric"])
compare = compare.assign(ours=compare["mean"].round(1), difference=(compare["mean"] - compare["paper"]).round(1))
compare.pivot_table(index="method", columns="metric", values=["ours", "paper", "difference"]).round(1)

# %%
fig, ax = plt.subplots(figsize=(7, 3.4))
shown = result[result.metric.isin(["planning_sat", "rollout_sat", "wall_cross"])]
shown.pivot_table(index="method", columns="metric", values="mean").reindex(methods).plot.bar(
    ax=ax, yerr=shown.pivot_table(index="method", columns="metric", values="std").reindex(methods), rot=15)
ax.set_ylabel("% of trials")
ax.set_title(f"Maze2d-Large avoidance ({profile}, {n_groups} x {group_size} trials, C1)")
fig.tight_layout()
FIGURES.mkdir(exist_ok=True)
for ext in ("png", "pdf"):
    fig.savefig(FIGURES / f"table1_{profile}.{ext}", dpi=120)

# %% [markdown]
# ## Where we differ from the paper, and why
# At `laptop` (2 groups of 100; results/table1_laptop.csv) the cells more than 10 points from
# the paper, and why:
# - **Diffuser** plans satisfy the formula more often (21.5 vs 9.5) and earn less reward
#   (90 vs 142): the laptop Large planner cuts through walls in 98% of its plans (README,
#   issue 4), so its paths skip blocks that a maze-bound path would cross, and controller C1
#   stalls at the walls on the way to the goal. The blocks are also this project's choice.
#   The same holds for every method's reward (C1: 64-90 here against the paper's 97-142).
# - **SafeDiffuser** rollouts satisfy more (41 vs 12.3): it keeps every waypoint outside the
#   barriers; its 6% planning failures are waypoints pushed past p_R beyond the right wall and
#   clipped back into the block when un-normalised; rollouts fail where a plan jumps across a
#   block between knots. Our barriers (superellipses through the squares' corners) may be
#   wider than the authors', which would keep rollouts further from the blocks.
# - **LTLDoG-S** rollouts (51.5 vs 73.0) and reward (64 vs 97): guided plans leave the data
#   manifold (all of them cross a wall), and C1 cannot follow them.
# - **LTLDoG-R** (78.0 planning vs 98.8, 56.5 rollout vs 92.0): its value net pools the
#   trajectory features by mean and max side by side (the profile's `value_pool`; the
#   authors flatten the last feature map, available as `value_pool="flatten"`), since
#   `G !p` is violated by one brief visit that a mean over time dilutes. Rollout is above
#   SafeDiffuser's 41.0, the paper's ordering; the shortfall against the paper comes from
#   the planner through walls (above) and from guidance at the authors' scale 50 that reaches
#   the goal in only 67.5% of plans.
# - **LTLDoG-R, mean-pooled value net** (`ltldog_r_meanpool`, the ablation; the project's
#   default before): the same algorithm, scale and training data; held-out sign accuracy at
#   t = 0 93.3% against mean+max's 96.9% (benchmarks/value_pooling.py avoid), planning 37.5 and
#   rollout 43.5, no clear lead over SafeDiffuser. On other starts scale 200 / 1000 reach
#   72 / 84% planning satisfaction with it but the goal in only 46 / 22% of plans
#   (benchmarks/avoid_sweep.py).
# - **LTLDoG-R, the authors' value net** (`ltldog_r_flatten`: the last feature map flattened
#   instead of pooled, as the authors' Maze2d `ValueClassifier`; 1.03M parameters at laptop
#   against 0.57M): planning 56.0, rollout 38.0, goal reached in 39.5% of plans. On held-out
#   windows its sign accuracy at t = 0 is 90.1% (mean+max 96.9%, mean 93.3%) and its MSE
#   0.084 (0.038, 0.061; benchmarks/value_pooling.py avoid 2 mean meanmax flatten): with
#   6,000 steps the larger head, tied to positions in the plan, learns the avoidance value
#   worse than a pooled one. At the paper's 125k steps this may differ.
