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
# which disjoint blocks satisfy trivially; see docs/maze2d-tables.md). Plans are rolled out with
# controller C1; the reward is D4RL's sparse reward summed over the episode, without
# penalty for entering a block. `wall_cross` (not in the paper) is the share of plans whose
# path enters a wall. LTLDoG-R's value model is trained on the 7 avoidance formulas
# `G !(...)` over the non-empty subsets of the blocks, the blocks being its propositions.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where plans are sampled, e.g. "cuda"
methods = ["diffuser", "safediffuser", "ltldog_s", "ltldog_r", "ltldog_s_recompute", "ltldog_r_meanpool",
           "ltldog_r_flatten"]  # last three: the project's variant, the mean-pooled ablation, the authors' value net
n_groups = None  # groups of trials; None: the profile's
group_size = None  # trials per group; None: the profile's

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt

from ltldog.experiments.avoid_table import avoid_trials
from ltldog.experiments.ltl_table import table
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import cells, compare, save_figure
from ltldog.experiments.run import Run
from ltldog.paths import RESULTS

run = Run(get_profile(profile), seed=seed, device=device)
sizes = run.profile.evaluation
n_groups, group_size = n_groups or sizes.avoid_groups, group_size or sizes.avoid_group_size

# %% [markdown]
# ## Trials
# Every method plans the same random starts (none inside a block) with the same noise; every
# plan is rolled out with C1 and C2 (Table IX reads the same cached trials).

# %%
trials = avoid_trials(run, methods, n_groups=n_groups, group_size=group_size)
result = table(trials[trials.controller == "C1"], by=("env", "method", "formulas", "controller"))
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"table1_{profile}.csv", index=False)
cells(result, ["method"], ["metric"], order=["planning_sat", "rollout_sat", "reward", "wall_cross", "goal_reached"],
      rows=methods)

# %% [markdown]
# ## Beside the paper
# Table I of the paper (10 groups of 100 trials), against ours (exact checker; for `G !...`
# the exact and DTL readings agree up to the DTL's strictness at a region's edge).

# %%
compare(result, "I", index=["method"])

# %%
fig, ax = plt.subplots(figsize=(7, 3.4))
shown = result[result.metric.isin(["planning_sat", "rollout_sat", "wall_cross"])]
shown.pivot_table(index="method", columns="metric", values="mean").reindex(methods).plot.bar(
    ax=ax, yerr=shown.pivot_table(index="method", columns="metric", values="std").reindex(methods), rot=15)
ax.set_ylabel("% of trials")
ax.set_title(f"Maze2d-Large avoidance ({profile}, {n_groups} x {group_size} trials, C1)")
fig.tight_layout()
save_figure(fig, f"table1_{profile}")

# %% [markdown]
# ## Where we differ from the paper, and why
# Read the cells above against the paper's. The causes of the gaps, method by method:
# - **Diffuser**: a planner that cuts through walls (`wall_cross`) skips blocks that a
#   maze-bound path would cross, so it can satisfy the formula more often than the paper's and
#   earn less reward, since controller C1 stalls at the walls on the way to the goal. The same
#   planner limits every method's reward. The blocks are also this project's choice.
# - **SafeDiffuser** keeps every waypoint outside the barriers; its planning failures are
#   waypoints pushed past p_R beyond the right wall and clipped back into the block when
#   un-normalised; rollouts fail where a plan jumps across a block between knots. Our barriers
#   (superellipses through the squares' corners) may be wider than the authors'.
# - **LTLDoG-S**: guided plans leave the data manifold (they cross walls), and C1 cannot follow them.
# - **LTLDoG-R**: its value net pools the trajectory features by mean and max side by side
#   (the profile's `value.pool`; the authors flatten the last feature map, `ltldog_r_flatten`),
#   since `G !p` is violated by one brief visit that a mean over time dilutes
#   (`ltldog_r_meanpool`; held-out sign accuracies of the three nets in
#   benchmarks/value_pooling.py). Guidance at the authors' scale 50 trades goal reaching for
#   satisfaction (`goal_reached`; larger scales in benchmarks/avoid_sweep.py).
