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
# # Table V: goals and LTLf in a lab and an office, in simulation
#
# The paper's last study plans for a quadruped in two rooms, a lab that mimics a studio
# apartment (a door, a kitchen, a narrow passageway) and an office (a door, a seat among
# desks), with a Diffuser trained on long trajectories of a navigation stack driving to random
# goals, and tests four kinds of GPT-4 formulas: `G !a`, `F a & F b`, `F(a & F b)` and
# `!b U a`. The robot and its scanned maps are out of reach; here the rooms are PointMaze
# layouts drawn from the paper's description (`ltldog.envs.rooms`), the data are four
# continuous streams per room of D4RL's expert driving to random goals (the paper's stream
# lengths), and every formula kind is instantiated over every pair of each room's three
# regions. Each (formula, goal) is planned from random starts outside the regions and the plan
# is executed by controller C1. The paper reports goal and LTLf rates on the robot (Table V)
# and, on all plans generated in simulation, satisfaction per task group (its appendix table:
# obstacle avoidance, temporal behaviours), 85.8 +- 14.0% for LTLDoG-S against 2.9 +- 5.4% for
# Diffuser.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
rooms = ["lab", "office"]
methods = ["diffuser", "ltldog_s", "ltldog_s_path", "ltldog_s_tracked"]
figure_formulas = {"lab": "!passage U kitchen", "office": "F (door & F seat)"}  # the paper's figure
figure_methods = ["diffuser", "ltldog_s_path"]
figure_plans = 4
workers = 0  # processes the trials run in (0: one per core)

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
import os

import matplotlib.pyplot as plt
import pandas as pd

from ltldog.experiments import maze_planning as mp
from ltldog.experiments import seeds
from ltldog.experiments.artifacts import ensure_dataset
from ltldog.experiments.methods import guidance, method_guides
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.report import cells, compare, save_figure
from ltldog.experiments.rooms import room_formulas, room_goals, room_profile, room_result, rooms_trials, task_summary
from ltldog.experiments.run import Run
from ltldog.experiments.value_model import Task
from ltldog.ltl import parse
from ltldog.paths import RESULTS
from ltldog.plots import draw_maze

base = get_profile(profile)
runs = {room: Run(room_profile(base, room), seed=seed) for room in rooms}
planners = {room: run.planner(room) for room, run in runs.items()}
pd.DataFrame([{"room": room, "kind": kind, "formulas": len(fs), "example": str(fs[-1]),
               "goals": str(room_goals(base, planners[room].maze, seed))}
              for room in rooms for kind, fs in room_formulas(planners[room].maze).items()])

# %% [markdown]
# ## The rooms, their data, and one formula each
#
# Left: the map, the regions and where the data go (visits per cell of a 0.1 grid, log scale).
# Middle and right: plans from the same starts to the same goal, unguided (Diffuser) and guided
# by LTLDoG-S on the path towards the paper's figure formula; dashed plans violate it.

# %%
columns = 1 + len(figure_methods)
fig, axes = plt.subplots(len(rooms), columns, figsize=(4.4 * columns, 3.6 * len(rooms)), squeeze=False)
for row, room in enumerate(rooms):
    planner = planners[room]
    stream = ensure_dataset(runs[room].profile, room, seed, progress=False)
    ax = draw_maze(planner.maze, ax=axes[row, 0], title=f"{room}: data ({len(stream):,} steps)")
    xy = stream.observations[:, :2]
    ax.hist2d(xy[:, 0], xy[:, 1], bins=[planner.maze.cols * 10, planner.maze.rows * 10],
              range=[[-planner.maze.cols / 2, planner.maze.cols / 2], [-planner.maze.rows / 2, planner.maze.rows / 2]],
              cmap="Blues", norm="log", zorder=0)
    goal = room_goals(base, planner.maze, seed)[0]
    planner = planner.on(planner.maze.with_goal(goal))
    phi = parse(figure_formulas[room])
    starts = mp.random_starts(planner.maze, figure_plans, seed=seeds.stream(seed, "figure", "table5", "starts", room))
    for col, method in enumerate(figure_methods, start=1):
        settings = guidance(method, runs[room].profile, Task(room, "ltl", (phi,)), seed)
        guide, _ = method_guides(settings, planner, [phi] * figure_plans)
        plans = planner.plan(starts, guide, seed=seeds.stream(seed, "figure", "table5", "noise", room))
        ok = mp.satisfaction(planner.maze, mp.upsample_plans(plans, planner.stride), [phi] * figure_plans)["exact"]
        ax = draw_maze(planner.maze, plans[ok], ax=axes[row, col],
                       title=f"{method}: {figure_formulas[room]} ({ok.sum()}/{figure_plans})")
        for plan in plans[~ok]:
            ax.plot(plan[:, 0], plan[:, 1], "--", lw=1.2, alpha=0.8)
fig.suptitle(f"The rooms ({profile})")
fig.tight_layout()
save_figure(fig, f"fig_rooms_{profile}")

# %% [markdown]
# ## The table
#
# Per room, method and formula set (each kind; "avoid" = the obstacle-avoidance kind `G !a`,
# "temporal" = the other three, the paper's two task groups; "all"), mean +- std over trial
# groups: the goal reached by the plan and by its execution, exact satisfaction of the plan's
# knots (`planning_sat`), of the path through them that C1 is given (`planning_sat_path`) and of
# the rollout, plans through a wall, the episode reward and the denoiser evaluations per plan.

# %%
trials = rooms_trials(base, rooms, methods, seed=seed, workers=workers or os.cpu_count() or 1)
result = room_result(trials)
RESULTS.mkdir(exist_ok=True)
result.to_csv(RESULTS / f"table5_rooms_{profile}.csv", index=False)
order = ["goal_reached", "rollout_goal", "planning_sat", "planning_sat_path", "rollout_sat", "wall_cross", "reward",
         "evaluations"]
cells(result[result.formulas.isin(["avoid", "temporal", "all"])], ["env", "formulas", "method"], ["metric"], order=order)

# %%
cells(result[~result.formulas.isin(["avoid", "temporal", "all"])], ["env", "formulas", "method"], ["metric"],
      order=["planning_sat_path", "rollout_sat", "goal_reached", "wall_cross"])

# %% [markdown]
# ## Against the paper
#
# Table V (the robot: goal and LTLf of executed trajectories) is read against our rollouts
# over all formulas; the appendix table (plans generated in simulation, per task group) against
# our plans' paths. The paper's robot trials are one selected sample per formula, ours every
# trial.

# %%
ours = result.assign(formulas=result["formulas"].replace({"all": "real"}))
ours = ours.assign(metric=ours["metric"].replace({"goal_reached": "plan_goal", "rollout_goal": "goal_reached"}))
compare(ours, "V")

# %%
compare(result, "VIII", metrics={"planning_sat": "planning_sat_path"})

# %%
task_summary(result)

# %%
fig, axes = plt.subplots(1, len(rooms), figsize=(5.5 * len(rooms), 3.4), squeeze=False, sharey=True)
for ax, room in zip(axes[0], rooms):
    part = result[(result.env == room) & result.formulas.isin(["always_not", "visit_all", "sequence", "avoid_until"])]
    part = part[part.metric.isin(["planning_sat_path", "rollout_sat"])]
    table = part.pivot_table(index="formulas", columns=["method", "metric"], values="mean", sort=False)
    table.plot.bar(ax=ax, rot=0, legend=ax is axes[0, 0])
    ax.set_title(f"{room}: exact satisfaction % ({profile})")
    ax.set_xlabel("")
axes[0, 0].legend(fontsize=6)
fig.tight_layout()
save_figure(fig, f"table5_rooms_{profile}")
