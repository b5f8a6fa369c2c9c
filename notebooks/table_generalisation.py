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
# # Beyond the paper: LTLDoG-R on formula shapes it never saw (U-Maze)
#
# The paper trains and tests LTLDoG-R on instances of one template, `!a U (b & (!c U d))`, so
# its "held out" formulas are other propositions in the same two shapes. Here LTLDoG-R's value
# model trains on a mixture of shapes (Until, sequences `F(a & F b)`, visit-all `F a & F b`) and
# is tested on the shapes with G (always-not `G !a`, reach-avoid `G !a & F b`, avoid-then-
# sequence `G !a & F(b & F c)`), which it never saw, beside other instances of its training
# shapes and the Table III formulas. The encoder has never seen a G node; the `until_form`
# variant rewrites every formula in Until, Not and true before encoding it (`G x = !(true U !x)`),
# so that a held-out shape is written with operators it has seen (the `ltldog_r_posterior` option
# reads the mixture's value model on the denoiser's predicted clean plan, its gradient taken
# through the denoiser as LTLDoG-S's: the value model at t = 0, no retraining). The compositional
# variant (`ltldog_r_compositional`, and in the posterior form `ltldog_r_compositional_posterior`)
# trains the value model on the mixture's temporal atoms (`F a`, an Until, a sequence) and reads
# each formula as the exact Boolean combination (min, max, negation) of its atoms' values, so
# `G !a & F b` is `min(-v(F a), v(F b))` (`ltldog.ltl.compose`). Diffuser, LTLDoG-S and the
# Table III value model plan the same starts with the same noise.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where plans are sampled, e.g. "cuda"
maze = "umaze"
methods = ["diffuser", "ltldog_s_recompute", "ltldog_r_template", "ltldog_r", "ltldog_r_until_form",
           "ltldog_r_compositional", "ltldog_r_compositional_posterior"]
# also possible: "ltldog_r_posterior" (the mixture's value model in LTLDoG-S's posterior form),
# "ltldog_r_until_form_posterior" (the Until-form model in that form)

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt
import pandas as pd

from ltldog.envs import maze2d
from ltldog.experiments.generalisation import generalisation_trials, shape_sets
from ltldog.experiments.ltl_table import table
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import cells, save_figure
from ltldog.experiments.run import Run
from ltldog.paths import RESULTS

run = Run(get_profile(profile), seed=seed, device=device)  # the protocol's value models train in fp32
mixture, sets = shape_sets(run.profile, maze2d.make(maze), seed)
pd.DataFrame([{"set": name, "formulas": len(fs), "example": str(fs[0])} for name, fs in sets.items()]
             + [{"set": "training mixture", "formulas": len(mixture), "example": str(mixture[-1])}])

# %%
trials = generalisation_trials(run, maze, methods)
result = table(trials)
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"table_generalisation_{profile}.csv", index=False)
order = ["planning_sat", "planning_sat_dtl", "rollout_sat", "wall_cross", "goal_reached"]
cells(result, ["formulas", "method"], ["metric"], order=order)

# %% [markdown]
# ## Exact planning satisfaction per shape, and the plans that cross a wall

# %%
fig, axes = plt.subplots(1, 2, figsize=(13, 3.8), sharey=False)
for ax, metric, label in zip(axes, ["planning_sat", "wall_cross"], ["plans satisfying (exact) %", "plans crossing a wall %"]):
    part = result[result.metric == metric]
    part.pivot_table(index="formulas", columns="method", values="mean").reindex(columns=methods).plot.bar(ax=ax, rot=30)
    ax.set_ylabel(label)
    ax.set_xlabel("")
    ax.get_legend().remove()
    for tick in ax.get_xticklabels():
        tick.set_ha("right")
axes[0].set_title(f"{maze}: training shapes, held-out shapes, Table III ({profile})")
axes[1].legend(*axes[1].get_legend_handles_labels(), fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1))
fig.tight_layout()
save_figure(fig, f"table_generalisation_{profile}")

# %% [markdown]
# ## The targets: held-out shapes and the Table III formulas

# %%
def mean(metric, method, sets_):
    part = result[(result.metric == metric) & (result.method == method) & result.formulas.isin(sets_)]
    return part["mean"].mean()


held = [s for s in sets if s.startswith("held_out:")]
seen = [s for s in sets if s.startswith("train:")]
rows = []
for method in [m for m in methods if m.startswith("ltldog_r")]:
    rows.append({"method": method,
                 "held-out shapes: exact planning %": mean("planning_sat", method, held),
                 "x Diffuser's": mean("planning_sat", method, held) / max(mean("planning_sat", "diffuser", held), 1e-9),
                 "walls, held-out shapes %": mean("wall_cross", method, held),
                 "walls, training shapes %": mean("wall_cross", method, seen),
                 "Table III formulas: exact planning %": mean("planning_sat", method, ["train", "test"])})
pd.DataFrame(rows).round(2)
