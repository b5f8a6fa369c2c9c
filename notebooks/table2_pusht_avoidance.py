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
# # Table II: avoidance on PushT
#
# Paper, Sec. V, Table II: the Diffusion Policy of H16 (16 actions planned, 8 executed per
# replan, closed loop) must push the T to its goal while its agent keeps out of one or two of
# four circular regions: `G !pi` for each region and `G (!pi & !pj)` for each pair, 10
# formulas, each from the authors' 50 test starts. LTLDoG-S guides every replan by the
# formula's value over the planned agent targets. Satisfaction is judged on the executed
# agent positions, by the exact LTLf checker and by the authors' reading (DTL value >= 0);
# the score is the episode's highest reward (the authors' final overlap). Each cell is the
# mean +- std over starts of the per-start mean over formulas, as the authors report it.
#
# Methods: `diffusion_policy` (unguided); `ltldog_s` (the true region radii, the exact LTLf
# evaluator); `ltldog_s_authors` (the authors' guide: their DTL evaluator, their 5 x scale 1
# and the radius their gradient pass inflates to about 230 px); `ltldog_r` (a value model over
# the noisy action window and the observations, trained on the 10 formulas' values of the
# demonstration windows' agent positions); `ltldog_r_actions` (this project's variant: the same
# value model with its targets read from the windows' planned agent targets, what guidance
# moves). `reading="authors"` reads the pair formulas as the authors' file parses (`(G !pi) & !pj`).

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where the policy samples, e.g. "cuda"
methods = ["diffusion_policy", "ltldog_s", "ltldog_r", "ltldog_r_actions"]  # the last: this project's variant
authors_guide = False  # True: add `ltldog_s_authors` (`make table2 AUTHORS=1`, about 2 h of one core more)
reading = "intended"  # the pair formulas: "intended" G (!pi & !pj), or "authors" (G !pi) & !pj
n_starts = None  # test starts; None: the profile's

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_ltl import set_trials, table_rows, trial_set
from ltldog.experiments.report import save_figure
from ltldog.paths import RESULTS

P = get_profile(profile)
if authors_guide and "ltldog_s_authors" not in methods:
    methods = methods + ["ltldog_s_authors"]
trial = trial_set(P, "avoid", reading=reading, n_starts=n_starts)  # the 10 formulas x the test starts, H16
formulas = trial.formulas
trials = {m: set_trials(P, trial, m, seed, device=device) for m in methods}
for m, t in trials.items():
    print(f"{m}: {len(t)} episodes, sampling {t['seconds_sampling'].iloc[0]:.2f} s per episode")

# %% [markdown]
# ## The table, beside the paper's

# %%
PAPER = {"diffusion_policy": (34.8, 18.0, 0.941), "ltldog_s": (85.6, 13.1, 0.890), "ltldog_r": (85.6, 12.5, 0.842)}
rows = [row for m, t in trials.items()
        for row in table_rows(t, method=m, formulas="avoid", seed=seed, task="h16", reading=reading)]
table = pd.DataFrame(rows)
RESULTS.mkdir(exist_ok=True)
table.to_csv(RESULTS / f"table2_pusht_avoidance_{profile}.csv", index=False)
cells = table.assign(cell=[f"{m:.1f} +- {s:.1f}" if metric != "score" else f"{m:.3f} +- {s:.3f}"
                           for m, s, metric in zip(table["mean"], table["std"], table["metric"])])
shown = cells.pivot(index="method", columns="metric", values="cell").reindex(methods)
shown["paper: satisfaction / score"] = [f"{PAPER[m][0]} +- {PAPER[m][1]} / {PAPER[m][2]}" if m in PAPER else "-"
                                       for m in shown.index]
shown

# %% [markdown]
# ## Satisfaction per formula

# %%
names = [str(f) for f in formulas]
fig, ax = plt.subplots(figsize=(10, 3.2))
width = 0.8 / len(methods)
for k, (m, t) in enumerate(trials.items()):
    per_formula = 100 * t.groupby("formula")["sat_exact"].mean().reindex(range(len(formulas)))
    ax.bar(np.arange(len(formulas)) + (k - (len(methods) - 1) / 2) * width, per_formula, width, label=m)
ax.set_xticks(range(len(formulas)), names, rotation=30, ha="right", fontsize=8)
ax.set_ylabel("satisfaction % (exact)")
ax.set_ylim(0, 100)
ax.legend(fontsize=8, ncol=len(methods))
fig.tight_layout()
save_figure(fig, f"table2_pusht_avoidance_{profile}")
