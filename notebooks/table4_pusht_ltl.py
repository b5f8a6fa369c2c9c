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
# # Table IV: temporal formulas on PushT
#
# Paper, Sec. V, Table IV: the Diffusion Policy of H192 plans one open-loop sequence of 191
# actions from each of the authors' 50 test starts, under each of the 36 Until formulas over
# the four regions (LTL2Action's Until_1_2_1_1, e.g. `!p1 U (p0 & (!p2 U p3))`): the first 30
# are the training set (LTLDoG-R's value model trains on them), the last 6 held out.
# Satisfaction is judged on the executed agent positions (exact LTLf, and the authors' reading
# DTL >= 0); the score is the episode's highest reward. Each cell is the mean +- std over
# starts of the per-start mean over a set's formulas.
#
# Methods: `diffusion_policy` (unguided); `ltldog_s` (the true radii, exact LTLf);
# `ltldog_r` (the value model over the noisy action window and the observations);
# `ltldog_s_authors` (their DTL, their 5 x scale 2, their inflated radius; optional);
# `ltldog_r_actions` (ours: the value model's targets over the planned actions),
# `ltldog_r_actions_select` (ours: the best of 3 such plans by that value model at t = 0) and
# `ltldog_r_margin` (ours: LTLDoG-R guiding each plan until its predicted value exceeds 0.3, not 0),
# `ltldog_r_guided_data` (ours: LTLDoG-R whose value model also trains on the executed plans of
# LTLDoG-S for each training formula from 10 starts of their own, outside the test and tuning starts) and
# `ltldog_r_positions` (ours: LTLDoG-R's gradient on the noisy actions, its value the exact soft
# LTLf value of each formula over the executed positions that a learned model predicts from them;
# `make table4-positions` runs it beside the unguided policy, `-p variant positions`).
# Beyond the paper, `ltldog_s_replan`, `ltldog_r_replan` and `ltldog_r_margin_replan` execute the
# same guides closed loop:
# a replan every 48 actions from the state reached, with each formula progressed by the
# positions already executed (the guide sees only what remains; a decided formula is planned
# unguided), warm-started from the rest of the previous plan at half depth.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where the policy samples, e.g. "cuda"
methods = ["diffusion_policy", "ltldog_s", "ltldog_r"]
n_starts = None  # test starts; None: the profile's
held_out_only = []  # methods run on the 6 held-out formulas only (a guided training column: ~4 h of one core at laptop)
variant = ""  # a name for a run over other methods: its CSV and figure are table4_pusht_ltl_{variant}_{profile}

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
name_of_run = "table4_pusht_ltl" + (f"_{variant}" if variant else "") + f"_{profile}"
sets = {name: trial_set(P, f"until-{name}", n_starts=n_starts) for name in ("train", "test")}  # 30 / 6 formulas, H192
unknown = sorted(set(held_out_only) - set(methods))
if unknown:
    raise ValueError(f"held_out_only names methods not in methods: {unknown}")
trials = {(m, name): set_trials(P, trial, m, seed, device=device) for m in methods for name, trial in sets.items()
          if name == "test" or m not in held_out_only}
for (m, name), t in trials.items():
    cost = f", {t['evaluations'].iloc[0]:.0f} denoiser rows" if "evaluations" in t else ""
    print(f"{m}, {name}: {len(t)} episodes, sampling {t['seconds_sampling'].iloc[0]:.2f} s{cost} per episode")

# %% [markdown]
# ## The table, beside the paper's

# %%
PAPER = {"diffusion_policy": (22.9, 30.7), "ltldog_s": (28.2, 43.0), "ltldog_r": (69.3, 66.0)}  # train / test
rows = [row for (m, name), t in trials.items()
        for row in table_rows(t, method=m, formulas=name, seed=seed, task="h192")]
table = pd.DataFrame(rows)
RESULTS.mkdir(exist_ok=True)
table.to_csv(RESULTS / f"{name_of_run}.csv", index=False)
cells = table.assign(cell=[f"{m:.1f} +- {s:.1f}" if metric != "score" else f"{m:.3f} +- {s:.3f}"
                           for m, s, metric in zip(table["mean"], table["std"], table["metric"])])
shown = cells.pivot(index="method", columns=["formulas", "metric"], values="cell").reindex(methods)
shown[("paper", "satisfaction train / test")] = [f"{PAPER[m][0]} / {PAPER[m][1]}" if m in PAPER else "-"
                                                 for m in shown.index]
shown

# %% [markdown]
# ## Satisfaction per formula

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), gridspec_kw={"width_ratios": [5, 1]}, sharey=True)
colours = {m: f"C{k}" for k, m in enumerate(methods)}
for ax, (name, trial) in zip(axes, sets.items()):
    formulas = trial.formulas
    shown_here = [m for m in methods if (m, name) in trials]  # bars side by side, only the columns run
    width = 0.8 / max(len(shown_here), 1)
    for k, m in enumerate(shown_here):
        per_formula = 100 * trials[m, name].groupby("formula")["sat_exact"].mean().reindex(range(len(formulas)))
        ax.bar(np.arange(len(formulas)) + (k - (len(shown_here) - 1) / 2) * width, per_formula, width,
               color=colours[m], label=m)
    ax.set_title(f"{name} formulas ({len(formulas)})")
    ax.set_xlabel("formula")
    ax.set_xticks(range(0, len(formulas), 5 if len(formulas) > 10 else 1))
axes[0].set_ylabel("satisfaction % (exact)")
axes[0].set_ylim(0, 100)
handles = {label: h for ax in axes for h, label in zip(*ax.get_legend_handles_labels())}
columns = max(1, min(len(handles), 4))
fig.legend(handles.values(), handles.keys(), fontsize=8, ncol=columns, loc="lower center")
fig.tight_layout(rect=(0, 0.06 * -(-len(handles) // columns) + 0.02, 1, 1))
save_figure(fig, name_of_run)
