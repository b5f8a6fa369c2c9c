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
# # PushT under an avoidance and a temporal formula
#
# Paper, Sec. V, the PushT figure: the same test start planned by Diffusion Policy, LTLDoG-S
# and LTLDoG-R, once under an avoidance formula (H16, closed loop, Table II's task) and once
# under a temporal one (H192, one open-loop plan, Table IV's task). Each row is one method's
# episode: the T (grey), the goal (green), the agent (blue) with its path so far, and the four
# regions p0..p3; the row's label says whether the executed agent positions satisfy the
# formula (exact LTLf) and the episode's score.

# %% tags=["parameters"]
profile = "laptop"
seed = 0
device = "cpu"  # where the policies sample, e.g. "cuda"
methods = ["diffusion_policy", "ltldog_s", "ltldog_r"]
avoid_formula = 4  # index into the 10 avoidance formulas: G (!p0 & !p1)
temporal_formula = 0  # index into the 30 training Until formulas
start = 0  # which test start (0: seed 100000)

# %%
from ltldog.experiments.parameters import check_parameters

check_parameters(globals())  # a mistyped papermill parameter or an unknown profile stops here

# %%
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_ltl import avoidance_formulas, guided_episodes, pusht_guidance, temporal_formulas
from ltldog.experiments.pusht_policy import ensure_policy
from ltldog.experiments.report import save_figure
from ltldog.plots import pusht_grid

P = get_profile(profile)
test_start = P.evaluation.pusht_first_seed + start
avoidance, (training, _) = avoidance_formulas(), temporal_formulas()
cases = {"h16": (avoidance[avoid_formula], avoidance), "h192": (training[temporal_formula], training)}
episodes = {}
for task, (formula, trained_on) in cases.items():
    policy = ensure_policy(P, task, seed, device=device, progress=False)
    for m in methods:
        run = guided_episodes(policy, [formula], [test_start], guidance=pusht_guidance(m, P, task, trained_on, seed),
                              seed=seed)
        episodes[task, m] = run
        print(f"{task}, {m}: {formula} {'satisfied' if run['sat_exact'][0] else 'violated'}, "
              f"score {run['score'][0]:.2f}")

# %% [markdown]
# ## Avoidance, H16 closed loop

# %%
def grid(task: str):
    formula = cases[task][0]
    rows = {f"{m}\n{'sat' if run['sat_exact'][0] else 'viol'}, {run['score'][0]:.2f}": run["states"][0]
            for (t, m), run in episodes.items() if t == task}
    return pusht_grid(rows, 6, title=f"{formula}, test start {test_start}")


save_figure(grid("h16"), f"fig_pusht_ltl_avoid_{profile}")

# %% [markdown]
# ## Temporal, H192 open loop

# %%
save_figure(grid("h192"), f"fig_pusht_ltl_temporal_{profile}")
