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
device = "cpu"  # where plans are sampled, e.g. "cuda" (untested here: no GPU was lent)
methods = ["diffuser", "safediffuser", "ltldog_s", "ltldog_r", "ltldog_s_recompute", "ltldog_r_meanpool",
           "ltldog_r_flatten"]
n_groups = None
group_size = None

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
trials = avoid_trials(P, methods, n_groups=n_groups or P.avoid_groups, group_size=group_size or P.avoid_group_size,
                      seed=seed, device=device)
result = table(trials, by=("env", "method", "formulas", "controller"))
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"table9_{profile}.csv", index=False)
cell = result.assign(value=result["mean"].map("{:.1f}".format) + " ± " + result["std"].map("{:.1f}".format))
cell.pivot_table(index="method", columns=["metric", "controller"], values="value", aggfunc="first").reindex(
    index=methods)[["planning_sat", "rollout_sat", "reward"]]

# %% [markdown]
# ## Beside the paper

# %%
PAPER = {  # method: (planning, rollout C1, rollout C2, reward C1, reward C2)
    "diffuser": (9.5, 11.0, 15.0, 142.2, 92.1), "safediffuser": (99.4, 12.3, 14.2, 135.8, 131.9),
    "ltldog_s": (99.0, 73.0, 90.6, 97.3, 36.2), "ltldog_r": (98.8, 92.0, 99.6, 127.1, 76.4)}
keys = [("planning_sat", "C1"), ("rollout_sat", "C1"), ("rollout_sat", "C2"), ("reward", "C1"), ("reward", "C2")]
paper = pd.DataFrame([dict(method=m, metric=k, controller=c, paper=v) for m, values in PAPER.items()
                      for (k, c), v in zip(keys, values)])
compare = result.merge(paper, on=["method", "metric", "controller"])
compare = compare.assign(ours=compare["mean"].round(1), difference=(compare["mean"] - compare["paper"]).round(1))
compare.pivot_table(index="method", columns=["metric", "controller"], values=["ours", "paper", "difference"]).round(1)

# %%
fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
for ax, metric in zip(axes, ["rollout_sat", "reward"]):
    part = result[result.metric == metric]
    part.pivot_table(index="method", columns="controller", values="mean").reindex(methods).plot.bar(ax=ax, rot=15)
    ax.set_title(f"{metric} ({profile})")
fig.tight_layout()
FIGURES.mkdir(exist_ok=True)
for ext in ("png", "pdf"):
    fig.savefig(FIGURES / f"table9_{profile}.{ext}", dpi=120)

# %% [markdown]
# ## Where we differ from the paper, and why
# C2 raises rollout satisfaction for every method, as in the paper (LTLDoG-S 91 vs 52,
# LTLDoG-R 88.5 vs 56.5 at `laptop`; the mean-pooled ablation 76 vs 44), but its reward is near
# 0 for every method (the paper: 36-132). This C2 (the D4RL expert's PD law aimed at each
# waypoint in turn, moving on within 0.1) tracks closely but slowly, about 1.2 units/s, and
# on Large it stops at the first wall a plan cuts through (the laptop Large planner crosses
# walls in 98% of its plans, issue 4): an agent that does not get far enters no block either.
# A stiffer C2 (p gain 30) reaches the goal on feasible U-Maze plans but on these Large plans
# no C2 setting does (benchmarks/README.md, "Controller C2's speed"). C2 is not in the
# authors' public code. The C1 columns are Table I's; its notebook gives the reasons for those
# cells.
