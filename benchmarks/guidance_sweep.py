"""Choosing the LTLDoG-S scale on formulas outside the evaluation set: 40 Until_1_2_1_1 formulas
not among the 200 of the evaluation, 3 trials each, on U-Maze at laptop.

    python benchmarks/guidance_sweep.py SCALE:RECOMPUTE [...]   e.g. 10:0 10:1 30:1
    python benchmarks/guidance_sweep.py r:SCALE c:SCALE [...]   LTLDoG-R / classifier guidance
    a further :T sets t_stopgrad (no guidance below step T of 256; default the profile's 2)
The learned guides are the laptop U-Maze models trained on the first 160 evaluation
formulas, so these 40 formulas are unseen by them, like the held-out set.
"""
import time, sys
from ltldog.envs import maze2d
from ltldog.experiments import maze_planning as mp
from ltldog.experiments.configs import LearnedGuidanceConfig
from ltldog.experiments.ltl_table import ltl_task, tuning_formulas
from ltldog.experiments.methods import PosteriorGuidance, posterior_guides
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.value_model import ensure_value_model, learned_guides, value_model_spec
P = get_profile("laptop"); maze = maze2d.make("umaze")
planner = ensure_planner(P, "umaze", 0, progress=False)
props = list(maze.regions)
tune = tuning_formulas(P, maze)
per = [f for f in tune for _ in range(3)]
starts = mp.random_starts(maze, len(per), seed=99)
specs = [arg.split(":") for arg in sys.argv[1:]]


def make_guide(kind, scale, recompute=False, t_stopgrad=P.posterior.t_stopgrad):
    if kind == "S":
        return posterior_guides(planner, per, PosteriorGuidance(scale, P.posterior.n_guide_steps, t_stopgrad,
                                                                recompute, "ltlf", False))
    model = ensure_value_model(value_model_spec(P, ltl_task(P, maze), "regressor" if kind == "R" else "classifier"))
    return learned_guides(model, maze, per, LearnedGuidanceConfig(scale, P.learned.n_guide_steps, t_stopgrad))


configs = [("diffuser", None)]
for a, b, *rest in specs:
    stop = int(rest[0]) if rest else P.posterior.t_stopgrad
    suffix = f" t_stopgrad {stop}" if rest else ""
    if a in ("r", "c"):
        configs.append((f"{a.upper()}{b}{suffix}", lambda a=a, b=b, stop=stop: make_guide(a.upper(), float(b), t_stopgrad=stop)))
    else:
        configs.append((f"S{a}{'r' if b == '1' else ''}{suffix}",
                        lambda a=a, b=b, stop=stop: make_guide("S", float(a), b == "1", t_stopgrad=stop)))
for name, guide_factory in configs:
    guide = None if guide_factory is None else guide_factory()
    t = time.perf_counter()
    plans = planner.plan(starts, guide, seed=0)
    sec = time.perf_counter() - t
    sat = mp.satisfaction(maze, plans, per)
    print(f"{name}: exact {100*sat['exact'].mean():.1f} dtl {100*sat['dtl'].mean():.1f} wall {100*mp.crosses_wall(maze, plans).mean():.1f} goal {100*mp.reaches_goal(maze, plans).mean():.0f} {sec:.1f}s", flush=True)
