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
from ltldog.experiments.planner import ensure_model
from ltldog.experiments.profiles import get_profile
from ltldog.ltl import parse
from ltldog.paths import FIGURES
from ltldog.plots import draw_maze

P = get_profile(profile)
phi = parse(formula)

# %%
fig, axes = plt.subplots(3, 3, figsize=(16, 13), gridspec_kw={"width_ratios": [5, 8, 12]})
for col, name in enumerate(maze2d.NAMES):
    maze = maze2d.make(name)
    diffusion, normalizer = ensure_model(P, name, seed)
    starts = mp.random_starts(maze, n_plans, seed=seed + 3)
    guides = {"Diffuser": None,
              "LTLDoG-S": mp.posterior_guides(maze, normalizer, [phi] * n_plans, scale=P.guide_scale,
                                              n_guide_steps=P.guide_steps, t_stopgrad=P.guide_t_stopgrad),
              "LTLDoG-S, recompute": mp.posterior_guides(
                  maze, normalizer, [phi] * n_plans, scale=P.guide_scale_recompute, recompute=True,
                  n_guide_steps=P.guide_steps, t_stopgrad=P.guide_t_stopgrad)}
    for row, (method, guide) in enumerate(guides.items()):
        plans = mp.plan(diffusion, normalizer, maze, starts, guide=guide, n_steps=P.sampling_steps, seed=seed)
        ok = mp.satisfaction(maze, plans, [phi] * n_plans)["exact"]
        ax = axes[row, col]
        draw_maze(maze, plans[ok], ax=ax, title=f"{method}, {name}: {ok.sum()}/{n_plans} satisfy")
        for plan in plans[~ok]:
            ax.plot(plan[:, 0], plan[:, 1], "--", lw=1.2, alpha=0.8)
fig.suptitle(f"$\\varphi$ = {formula} ({profile})")
fig.tight_layout()
FIGURES.mkdir(exist_ok=True)
for ext in ("png", "pdf"):
    fig.savefig(FIGURES / f"fig_maze2d_ltl_{profile}.{ext}", dpi=120)
