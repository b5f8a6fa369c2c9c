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
# # PushT: the world, the four regions and the expert demonstrations
#
# The paper's PushT experiments (Sec. V, Tables II and IV) push a T-shaped block onto a goal
# pose while the agent's path obeys an LTLf formula over four circular regions p0..p3 of the
# agent position (the authors' `pusht_constraints.py`). The 206 human demonstrations and the
# authors' augmented set cannot be downloaded here, so this project generates its own with a
# sampling-based MPC expert that uses copies of the pymunk world as its model, with every
# target within 40 px of the agent and random detours through the workspace and the regions
# (`ltldog.data.pusht_expert`). The base set of 206 episodes ships with the repository.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
n_frames = 6

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ltldog.data.pusht import episodes, load_demos
from ltldog.envs import pusht
from ltldog.experiments.report import save_figure
from ltldog.paths import RESULTS
from ltldog.plots import draw_pusht, pusht_strip

demos = load_demos()
eps = episodes(demos)
lengths = np.array([len(e["state"]) for e in eps])
print(f"{len(eps)} episodes, {len(demos['state'])} frames; length median {np.median(lengths):.0f}, "
      f"mean {lengths.mean():.0f} +- {lengths.std():.0f} (human set: 125 +- 36)")

# %% [markdown]
# ## Where the agent goes
# Density of agent positions over all demonstrations, with the regions and the goal pose; the
# share of episodes whose agent enters each region is what the LTL tasks can learn from.

# %%
visits = np.array([(pusht.label(e["state"][:, :2]).numpy() > 0).any(0) for e in eps])
summary = pd.DataFrame({"env": "pusht", "method": "expert", "formulas": "-",
                        "metric": ["episode_length"] + [f"enters_{p}" for p in pusht.REGIONS],
                        "mean": [lengths.mean(), *(100 * visits.mean(0))],
                        "std": [lengths.std(), *(100 * visits.std(0))], "n_groups": len(eps), "seed": seed})
RESULTS.mkdir(exist_ok=True)
summary.to_csv(RESULTS / f"pusht_demos_{profile}.csv", index=False)
summary

# %%
fig, axes = plt.subplots(1, 2, figsize=(7.0, 3.6))
draw_pusht(eps[seed]["state"][0], ax=axes[0], title="regions, goal (green) and a start")
axes[1].hist2d(demos["state"][:, 0], demos["state"][:, 1], bins=64, range=[[0, 512], [0, 512]], cmap="Blues")
draw_pusht(eps[seed]["state"][-1], ax=axes[1], title="agent positions over all demonstrations")
fig.tight_layout()
save_figure(fig, f"pusht_world_{profile}", formats=("png",), dpi=150)

# %% [markdown]
# ## One demonstration

# %%
strip = pusht_strip(eps[seed]["state"], n_frames, title=f"expert demonstration {seed}")
save_figure(strip, f"pusht_demo_{profile}", formats=("png",), dpi=150)
