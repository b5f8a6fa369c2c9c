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
# # Table IX: controllers C1 and C2 in the Maze2d-Large avoidance task
#
# Paper, appendix, "Comparison of Controllers in Avoidance Tasks in Maze2d": the Table I
# plans rolled out with Diffuser's tracker C1 (aim at the next waypoint, gain 1 on position
# and velocity error) and with C2 (visit every waypoint in order with a stiffer PD law).
# C2 follows the plan more closely, so a safe plan stays safe more often in its rollout; it
# is slower, so the unconstrained reward falls.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where plans are sampled, e.g. "cuda"
methods = ["diffuser", "safediffuser", "ltldog_s", "ltldog_r", "ltldog_s_recompute", "ltldog_r_meanpool",
           "ltldog_r_flatten"]
n_groups = None
group_size = None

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
trials = avoid_trials(run, methods, n_groups=n_groups, group_size=group_size)
result = table(trials, by=("env", "method", "formulas", "controller"))
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"table9_{profile}.csv", index=False)
cells(result[result.metric.isin(["planning_sat", "rollout_sat", "reward"])], ["method"], ["metric", "controller"],
      rows=methods)

# %% [markdown]
# ## Beside the paper

# %%
compare(result, "IX", index=["method"])

# %%
fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
for ax, metric in zip(axes, ["rollout_sat", "reward"]):
    part = result[result.metric == metric]
    part.pivot_table(index="method", columns="controller", values="mean").reindex(methods).plot.bar(ax=ax, rot=15)
    ax.set_title(f"{metric} ({profile})")
fig.tight_layout()
save_figure(fig, f"table9_{profile}")

# %% [markdown]
# ## Where we differ from the paper, and why
# Read the C2 cells against C1's above. This C2 (the D4RL expert's PD law aimed at each
# waypoint in turn, moving on within 0.1) tracks closely but slowly, about 1.2 units/s, and
# on Large it stops at the first wall a plan cuts through (`wall_cross` in Table I): an agent
# that does not get far enters no block either, and earns little reward. A stiffer C2 (p gain
# 30) reaches the goal on feasible U-Maze plans but on plans through walls no C2 setting does
# (benchmarks/README.md, "Controller C2's speed"). C2 is not in the authors' public code. The
# C1 columns are Table I's; its notebook gives the reasons for those cells.
