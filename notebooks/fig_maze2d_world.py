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
# # Maze2d: the three mazes, their regions and the regenerated data
#
# The paper's Maze2d experiments (Sec. V, Fig. "Temporal Constraints in Maze2D (a): *Each maze
# has 6 non-overlapping regions*", and the Maze2d-Large avoidance task of Table I with the
# unsafe blocks $p_L$, $p_M$, $p_R$) run in D4RL's U-Maze, Medium and Large. D4RL's datasets
# cannot be downloaded here, so each maze's data is regenerated in gymnasium-robotics with
# D4RL's expert (one continuous stream to random goals) and stored with Minari.
#
# Regions p0..p5 are the authors' squares converted exactly from D4RL's frame, so they keep
# D4RL's 0.2 offset from the cell centres; the avoidance blocks are this project's choice
# (the authors' code has none; see docs/maze2d-world.md).

# %% tags=["parameters"]
profile = "laptop"
seed = 0
n_trajectories = 4

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import matplotlib.pyplot as plt

from ltldog.data.maze2d import sample_episodes
from ltldog.envs import maze2d
from ltldog.experiments import seeds
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import save_figure
from ltldog.plots import draw_maze

P = get_profile(profile)

# %% [markdown]
# ## Data: one stream per maze

# %%
streams = {name: ensure_dataset(P, name, seed, progress=False) for name in maze2d.NAMES}
for name, stream in streams.items():
    print(f"{name:>6}: {len(stream):>9,} steps, {len(stream.episodes()):>6,} goals pursued")

# %% [markdown]
# ## The mazes, the regions p0..p5, the goal and a few dataset episodes

# %%
fig, axes = plt.subplots(1, 4, figsize=(19, 4.6), gridspec_kw={"width_ratios": [5, 8, 12, 12]})
for ax, name in zip(axes, maze2d.NAMES):
    shown = sample_episodes(streams[name], n_trajectories, seeds.stream(seed, "figure", "fig_maze2d_world", name))
    draw_maze(maze2d.make(name), shown, ax=ax)
draw_maze(maze2d.make("large"), regions={}, avoid=True, ax=axes[3],
          title="Maze2d large: avoidance blocks (Table I)")
fig.tight_layout()
save_figure(fig, f"maze2d_world_{profile}", formats=("png",))
