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
# # Table VI: ablation, binary classifier guidance against LTLDoG-R (U-Maze)
#
# Paper, Sec. V, "Ablation study": the value network of LTLDoG-R trained on binary labels
# (satisfied or not, logistic loss) and guiding by the gradient of log p(satisfied), against
# the same network regressing the real-valued formula value (LTLDoG-R) and unguided
# Diffuser, on the Table III U-Maze formulas (first 160 train, last 40 held out). Both value
# models read the noisy trajectory; the trials are the Table III ones where they overlap.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where plans are sampled, e.g. "cuda" (untested here: no GPU was lent)
methods = ["diffuser", "classifier", "ltldog_r"]
n_trials = None  # trials per formula (= groups); None: the profile's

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
trials = maze_trials(P, "umaze", methods, seed=seed, device=device, n_trials=n_trials)
result = table(trials)
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"table6_{profile}.csv", index=False)
cell = result.assign(value=result["mean"].map("{:.1f}".format) + " ± " + result["std"].map("{:.1f}".format))
order = ["planning_sat", "rollout_sat", "planning_sat_dtl", "rollout_sat_dtl", "reward", "wall_cross"]
cell.pivot_table(index=["method", "formulas"], columns="metric", values="value", aggfunc="first").reindex(
    columns=order)

# %% [markdown]
# ## Beside the paper (the authors' DTL reading)

# %%
PAPER = {("diffuser", "train"): (31.1, 31.0, 32.5), ("diffuser", "test"): (33.9, 34.1, 35.6),
         ("classifier", "train"): (41.1, 40.6, 33.9), ("classifier", "test"): (40.0, 41.8, 35.3),
         ("ltldog_r", "train"): (56.3, 51.3, 31.5), ("ltldog_r", "test"): (57.7, 52.1, 32.3)}
paper = pd.DataFrame([dict(method=m, formulas=f, metric=k, paper=v) for (m, f), values in PAPER.items()
                      for k, v in zip(["planning_sat_dtl", "rollout_sat_dtl", "reward"], values)])
compare = result.merge(paper, on=["method", "formulas", "metric"])
compare = compare.assign(ours=compare["mean"].round(1), difference=(compare["mean"] - compare["paper"]).round(1))
compare.pivot_table(index=["method", "formulas"], columns="metric", values=["ours", "paper", "difference"]).round(1)

# %%
fig, ax = plt.subplots(figsize=(7, 3.4))
part = result[result.metric.isin(["planning_sat_dtl", "rollout_sat_dtl"])]
part.pivot_table(index="method", columns=["formulas", "metric"], values="mean").reindex(methods).plot.bar(ax=ax, rot=0)
ax.set_ylabel("% of trials (DTL reading)")
ax.set_title(f"U-Maze: classifier vs regressor guidance ({profile})")
ax.legend(fontsize=7)
fig.tight_layout()
FIGURES.mkdir(exist_ok=True)
for ext in ("png", "pdf"):
    fig.savefig(FIGURES / f"table6_{profile}.{ext}", dpi=120)

# %% [markdown]
# ## Where we differ from the paper, and why
# The measured laptop figures are in the README (Table VI section). The ordering the paper
# reports (Diffuser < classifier < LTLDoG-R) is the claim under test; the levels depend on
# the laptop planner and value models (smaller, trained for 6,000 steps) and on our
# re-sampled formula set (README, Table III).
