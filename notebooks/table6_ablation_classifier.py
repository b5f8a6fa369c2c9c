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
device = "cpu"  # where plans are sampled, e.g. "cuda"
methods = ["diffuser", "classifier", "ltldog_r"]
n_trials = None  # trials per formula (= groups); None: the profile's

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt

from ltldog.experiments.ltl_table import maze_trials, table
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import cells, compare, save_figure
from ltldog.experiments.run import Run
from ltldog.paths import RESULTS

run = Run(get_profile(profile), seed=seed, device=device)
trials = maze_trials(run, "umaze", methods, n_trials=n_trials)
result = table(trials)
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"table6_{profile}.csv", index=False)
order = ["planning_sat", "rollout_sat", "planning_sat_dtl", "rollout_sat_dtl", "reward", "wall_cross"]
cells(result, ["method", "formulas"], ["metric"], order=order)

# %% [markdown]
# ## Beside the paper (the authors' DTL reading)

# %%
compare(result, "VI", metrics={"planning_sat": "planning_sat_dtl", "rollout_sat": "rollout_sat_dtl"},
        index=["method", "formulas"])

# %%
fig, ax = plt.subplots(figsize=(7, 3.4))
part = result[result.metric.isin(["planning_sat_dtl", "rollout_sat_dtl"])]
part.pivot_table(index="method", columns=["formulas", "metric"], values="mean").reindex(methods).plot.bar(ax=ax, rot=0)
ax.set_ylabel("% of trials (DTL reading)")
ax.set_title(f"U-Maze: classifier vs regressor guidance ({profile})")
ax.legend(fontsize=7)
fig.tight_layout()
save_figure(fig, f"table6_{profile}")

# %% [markdown]
# ## Where we differ from the paper, and why
# The measured laptop figures are in docs/maze2d-tables.md (Table VI section). The ordering the paper
# reports (Diffuser < classifier < LTLDoG-R) is the claim under test; the levels depend on
# the laptop planner and value models (smaller, trained for 6,000 steps) and on the planner's
# quality (Table III's notebook).
