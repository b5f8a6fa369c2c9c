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
# # Figure: plans under an LTLf formula in Maze2d
#
# The paper's Maze2d LTL figure: plans of Diffuser and LTLDoG-S under
# $\varphi = \neg p_3 \;\mathsf{U}\; (p_5 \wedge (\neg p_2 \;\mathsf{U}\; p_0))$ — reach p5 without
# passing p3, then p0 without passing p2 — on each maze, regions coloured. A plan drawn
# solid satisfies the formula (exact checker); dashed, it does not. The third row is this
# project's LTLDoG-S variant that recomputes the gradient before every repeat.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
formula = "!p3 U (p5 & (!p2 U p0))"
n_plans = 4

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt

from ltldog.envs import maze2d
from ltldog.experiments import maze_planning as mp
from ltldog.experiments import seeds
from ltldog.experiments.ltl_table import ltl_task
from ltldog.experiments.methods import guidance, method_guides
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import save_figure
from ltldog.experiments.run import Run
from ltldog.ltl import parse
from ltldog.plots import draw_maze

run = Run(get_profile(profile), seed=seed)
phi = parse(formula)
methods = {"Diffuser": "diffuser", "LTLDoG-S": "ltldog_s", "LTLDoG-S, recompute": "ltldog_s_recompute"}

# %%
fig, axes = plt.subplots(3, 3, figsize=(16, 13), gridspec_kw={"width_ratios": [5, 8, 12]})
for col, name in enumerate(maze2d.NAMES):
    planner = run.planner(name)
    starts = mp.random_starts(planner.maze, n_plans, seed=seeds.stream(seed, "figure", "fig_maze2d_ltl", "starts", name))
    for row, (title, method) in enumerate(methods.items()):
        settings = guidance(method, run.profile, ltl_task(run.profile, planner.maze, seed), seed)
        guide, _ = method_guides(settings, planner, [phi] * n_plans)
        plans = planner.plan(starts, guide, seed=seeds.stream(seed, "figure", "fig_maze2d_ltl", "noise", name))
        ok = mp.satisfaction(planner.maze, plans, [phi] * n_plans)["exact"]
        ax = axes[row, col]
        draw_maze(planner.maze, plans[ok], ax=ax, title=f"{title}, {name}: {ok.sum()}/{n_plans} satisfy")
        for plan in plans[~ok]:
            ax.plot(plan[:, 0], plan[:, 1], "--", lw=1.2, alpha=0.8)
fig.suptitle(f"$\\varphi$ = {formula} ({profile})")
fig.tight_layout()
save_figure(fig, f"fig_maze2d_ltl_{profile}")
