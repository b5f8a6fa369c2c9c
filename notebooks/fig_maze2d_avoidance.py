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
# # Safe planning in Maze2d-Large (the paper's avoidance figure)
#
# Paper, Fig. "Examples of safe planning in Maze2d-Large": plans of Diffuser, SafeDiffuser,
# LTLDoG-S and LTLDoG-R from the same starts, the unsafe blocks p_L, p_M, p_R in red and the
# goal shaded. The paper notes that SafeDiffuser's plans are discontinuous: its filter moves
# single waypoints out of the blocks, so a plan can jump across a block between two knots.
# The dashed red outlines are the superellipses SafeDiffuser's barriers use (the squares,
# "slightly reshaped" to the rounded shape through their corners). The last panel is the
# project's LTLDoG-R variant whose value net pools its features by mean and max (Table I).

# %% tags=["parameters"]
profile = "laptop"
seed = 0
n_plans = 4

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt
import numpy as np

from ltldog.experiments import maze_planning as mp
from ltldog.experiments.avoid_table import AVOID_FORMULA, avoid_planner, avoid_plans
from ltldog.experiments.methods import cbf_guide
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import save_figure
from ltldog.experiments.run import Run
from ltldog.ltl import parse
from ltldog.plots import draw_maze

run = Run(get_profile(profile), seed=seed, progress=False)
planner = avoid_planner(run)
barriers = cbf_guide(planner, run.profile.cbf).barriers

# %%
methods = {"Diffuser": "diffuser", "SafeDiffuser": "safediffuser", "LTLDoG-S": "ltldog_s", "LTLDoG-R": "ltldog_r",
           "LTLDoG-R, mean-pooled value net": "ltldog_r_meanpool"}
fig, axes = plt.subplots(2, 3, figsize=(21, 10))
axes[-1, -1].axis("off")
theta = np.linspace(0, 2 * np.pi, 200)
for ax, (title, method) in zip(axes.ravel(), methods.items()):
    plans = avoid_plans(run, method, n_plans)
    ok = mp.satisfaction(planner.maze, plans, [parse(AVOID_FORMULA)] * n_plans)["exact"]
    draw_maze(planner.maze, plans, ax=ax, regions={}, avoid=True,
              title=f"{title}: {ok.sum()}/{n_plans} avoid the blocks")
    for b in barriers:
        r = b.half_width * (np.abs(np.cos(theta)) ** b.power + np.abs(np.sin(theta)) ** b.power) ** (-1 / b.power)
        ax.plot(b.centre[0] + r * np.cos(theta), b.centre[1] + r * np.sin(theta), "r--", lw=0.8)
    for plan in plans:
        ax.plot(plan[:, 0], plan[:, 1], ".", ms=2, color="k", alpha=0.5)  # the knots: jumps show
fig.suptitle(f"$\\varphi$ = {AVOID_FORMULA} ({profile})")
fig.tight_layout()
save_figure(fig, f"fig_maze2d_avoidance_{profile}")
