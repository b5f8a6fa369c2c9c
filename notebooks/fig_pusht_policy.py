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
# # PushT: Diffusion Policy, closed loop (H16) and open loop (H192)
#
# The baseline both PushT tables share (paper Sec. V, Tables II and IV): Diffusion Policy's
# low-dimensional policy (a 1-D conditional U-Net over the action sequence, FiLM-conditioned
# on the last two observations: 9 block keypoints and the agent position) trained on the
# project's expert demonstrations (at `laptop`: H16 on the 206 base episodes, H192 on the
# augmented set of 406; docs/pusht-policy.md has the sizing study). H16 plans 16 actions and executes 8 before replanning
# (receding horizon, the avoidance table's task); H192 executes one open-loop plan of 191
# actions (the temporal table's task). Both start from the authors' test starts (seeds
# 100000 on, the LTL env's initial-state draw); the score is the authors': the episode's
# highest reward, clip(coverage / 0.95, 0, 1); success is coverage above 0.95.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where the policies sample, e.g. "cuda"
n_show = 3  # test starts drawn as frame strips

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import numpy as np
import pandas as pd

from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_policy import TASKS, cached_episodes, ensure_policy
from ltldog.experiments.report import save_figure
from ltldog.paths import RESULTS
from ltldog.plots import pusht_strip

P = get_profile(profile)
starts = P.evaluation.pusht_seeds()
runs = {}
for name in TASKS:
    policy = ensure_policy(P, name, seed, device=device, progress=False)
    runs[name] = cached_episodes(policy, starts, seed=seed)
    params = sum(p.numel() for p in policy.diffusion.parameters())
    print(f"{name}: {params:,} parameters, {len(policy.training['losses']):,} training steps "
          f"({policy.training['steps_per_second']:.2f} steps/s in its last run); score {runs[name]['score'].mean():.3f} +- "
          f"{runs[name]['score'].std():.3f}, success {100 * runs[name]['success'].mean():.0f}%, "
          f"sampling {runs[name]['seconds_sampling'][0]:.2f} s per episode")

# %% [markdown]
# ## Scores on the test starts

# %%
rows = [{"env": "pusht", "method": "diffusion_policy", "formulas": "-", "metric": metric,
         "mean": float(np.mean(values)), "std": float(np.std(values)), "n_groups": len(starts), "seed": seed,
         "task": name}
        for name, run in runs.items()
        for metric, values in (("score", run["score"]), ("success", 100.0 * run["success"]),
                               ("sampling_seconds", run["seconds_sampling"]))]
table = pd.DataFrame(rows)
RESULTS.mkdir(exist_ok=True)
table.to_csv(RESULTS / f"fig_pusht_policy_{profile}.csv", index=False)
table.pivot_table(index="task", columns="metric", values="mean").round(3)

# %% [markdown]
# ## Rollouts from the first test starts

# %%
for name, run in runs.items():
    for k in range(min(n_show, len(starts))):
        strip = pusht_strip(run["states"][k], 6, title=f"{name}, test start {starts[k]}: score {run['score'][k]:.2f}")
        save_figure(strip, f"fig_pusht_policy_{name}_{k}_{profile}", formats=("png",), dpi=120)
