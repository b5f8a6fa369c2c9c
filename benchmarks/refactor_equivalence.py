"""Identical plans from the experiment layer before and after its refactor (same weights, starts, noise).

The old side runs against a checkout of the code before the refactor (commit 7fafd48) and
its smoke artifacts; it plans one fixed batch per method and saves the plans with every
weight it used. The new side loads those weights into the new objects (`Planner`, the value
models), plans the same starts with the same noise seed, and compares.

    PYTHONPATH=/path/to/old/checkout LTLDOG_ARTIFACTS=/tmp/old_art python benchmarks/refactor_equivalence.py old OUT.pt
    python benchmarks/refactor_equivalence.py new OUT.pt
    [PYTHONPATH=/path/to/old/checkout] python benchmarks/refactor_equivalence.py signatures old|new

`signatures` prints the parameter counts of the functions the refactor narrowed.
"""
from __future__ import annotations

import dataclasses
import sys

import numpy as np
import torch

UMAZE_METHODS = ("diffuser", "ltldog_s", "ltldog_r", "classifier", "ltldog_s_dtl", "ltldog_s_recompute",
                 "ltldog_s_refine", "ltldog_r_meanpool", "ltldog_r_flatten")
AVOID_METHODS = ("diffuser", "safediffuser", "ltldog_s", "ltldog_r", "ltldog_s_recompute", "ltldog_r_meanpool",
                 "ltldog_r_flatten")
N, NOISE_SEED, SHIFT = 16, 123, 1.0


def old_side(out: str) -> None:
    from ltldog.data.windows import WindowDataset
    from ltldog.envs import maze2d
    from ltldog.experiments import avoid_table as at
    from ltldog.experiments import ltl_table as lt
    from ltldog.experiments import maze_planning as mp
    from ltldog.experiments.artifacts import ensure_dataset
    from ltldog.experiments.planner import ensure_model
    from ltldog.experiments.profiles import get_profile
    from ltldog.experiments.regressor import ensure_regressor, task_maze
    from ltldog.ltl import parse

    P = get_profile("smoke")
    saved = {"plans": {}, "planners": {}, "value_models": {}}
    maze = maze2d.make("umaze")
    diffusion, normalizer = ensure_model(P, "umaze", 0, progress=False)
    sets = lt.formula_sets(P, maze, 0)
    per_row = (sets["train"] + sets["test"])[:N // 2] * 2
    starts = mp.random_starts(maze, N, seed=11)
    windows = WindowDataset(ensure_dataset(P, "umaze", 0, progress=False), maze, P.knots("umaze"), P.stride)
    saved["planners"]["umaze"] = {"ema": diffusion.state_dict(), "low": normalizer.low, "high": normalizer.high,
                                  "max_knot_step": mp.max_knot_step(windows)}
    saved.update(formulas=[str(f) for f in per_row], starts=starts)
    for method in UMAZE_METHODS:
        guide, refiner = lt.method_guides(method, P, maze, "umaze", normalizer, per_row, sets["train"], 0)
        saved["plans"][f"umaze/{method}"] = mp.plan(diffusion, normalizer, maze, starts, guide=guide,
                                                    refiner=refiner, n_steps=P.sampling_steps, seed=NOISE_SEED)
    from ltldog.experiments.regressor import learned_guides

    for kind, pool in (("regressor", None), ("classifier", None), ("regressor", "mean"), ("regressor", "flatten")):
        model = ensure_regressor(P, "umaze", sets["train"], 0, kind=kind, pool=pool, progress=False)
        saved["value_models"][f"umaze/{kind}/{pool or P.value_pool}"] = {k: v.clone() for k, v in model.state_dict().items()}
        if pool is None:  # the smoke nets predict "satisfied" everywhere: shift them so that they guide
            model.net.head[2].bias.data -= SHIFT
            saved["value_models"][f"umaze/{kind}/shifted"] = model.state_dict()
            guide = learned_guides(model, maze, per_row, scale=P.regressor_guide_scale, n_guide_steps=P.guide_steps,
                                   t_stopgrad=P.guide_t_stopgrad)
            saved["plans"][f"umaze/{kind}, head bias -{SHIFT}"] = mp.plan(
                diffusion, normalizer, maze, starts, guide=guide, n_steps=P.sampling_steps, seed=NOISE_SEED)
    avoid = task_maze("large", "avoid")
    diffusion, normalizer = ensure_model(P, "large", 0, progress=False)
    saved["planners"]["large"] = {"ema": diffusion.state_dict(), "low": normalizer.low, "high": normalizer.high}
    avoid_starts = at.avoid_starts(avoid, N, 5)
    saved["avoid_starts"] = avoid_starts
    avoid_rows = [parse(at.AVOID_FORMULA)] * N
    for method in AVOID_METHODS:
        guide = at._guide(method, P, avoid, normalizer, avoid_rows, 0)
        saved["plans"][f"avoid/{method}"] = mp.plan(diffusion, normalizer, avoid, avoid_starts, guide=guide,
                                                    n_steps=P.sampling_steps, seed=NOISE_SEED)
    for pool in (None, "mean", "flatten"):
        model = ensure_regressor(P, "large", at.avoid_formulas(), 0, regions="avoid", pool=pool, progress=False)
        saved["value_models"][f"avoid/regressor/{pool or P.value_pool}"] = model.state_dict()
    torch.save(saved, out)
    print(f"old side: {len(saved['plans'])} plan batches -> {out}")


def new_side(out: str) -> None:
    from ltldog.data.windows import MAZE2D_FIELDS, Normalizer
    from ltldog.envs import maze2d
    from ltldog.experiments import methods as me
    from ltldog.experiments.avoid_table import avoid_task
    from ltldog.experiments.planner import Planner, build_diffusion
    from ltldog.experiments.profiles import get_profile
    from ltldog.experiments.value_model import build_value_model, learned_guides
    from ltldog.ltl import parse, vocabulary

    old = torch.load(out, weights_only=False)
    P = get_profile("smoke")

    def planner(name: str, maze) -> Planner:
        state = old["planners"][name]
        diffusion = build_diffusion(P.planner_for(name))
        diffusion.load_state_dict(state["ema"])
        return Planner(diffusion, Normalizer(state["low"], state["high"], MAZE2D_FIELDS), maze, P.sampling,
                       stride=P.planner.stride, max_knot_step=state.get("max_knot_step"))

    def guides(method: str, plan: Planner, task, formulas, prefix: str):
        m = me.get_method(method)
        if m.guide in ("regressor", "classifier"):  # the old weights instead of the cache's
            spec = me.guidance(method, P, task).value_model
            model = build_value_model(spec, len(vocabulary(list(plan.maze.regions))))
            model.load_state_dict(old["value_models"][f"{prefix}/{spec.kind}/{spec.pool}"])
            return learned_guides(model.eval(), plan.maze, formulas, P.learned), None
        return me.method_guides(me.guidance(method, P, task), plan, formulas)

    from ltldog.experiments.ltl_table import ltl_task

    umaze = planner("umaze", maze2d.make("umaze"))
    formulas = [parse(f) for f in old["formulas"]]
    task = ltl_task(P, umaze.maze)
    results = []
    for method in UMAZE_METHODS:
        guide, refiner = guides(method, umaze, task, formulas, "umaze")
        results.append((f"umaze/{method}", umaze.plan(old["starts"], guide, refiner, seed=NOISE_SEED)))
    for kind in ("regressor", "classifier"):
        spec = me.guidance("ltldog_r", P, task).value_model
        model = build_value_model(dataclasses.replace(spec, kind=kind), len(vocabulary(list(umaze.maze.regions))))
        model.load_state_dict(old["value_models"][f"umaze/{kind}/shifted"])
        guide = learned_guides(model.eval(), umaze.maze, formulas, P.learned)
        results.append((f"umaze/{kind}, head bias -{SHIFT}", umaze.plan(old["starts"], guide, seed=NOISE_SEED)))
    large = planner("large", avoid_task().maze())
    rows = [parse("G !(pl | pm | pr)")] * N
    for method in AVOID_METHODS:
        guide, _ = guides(method, large, avoid_task(), rows, "avoid")
        results.append((f"avoid/{method}", large.plan(old["avoid_starts"], guide, seed=NOISE_SEED)))
    print("| batch | plans | max abs difference old/new | identical | max abs difference from unguided |\n"
          "|---|---|---|---|---|")
    for name, plans in results:
        ref, unguided = old["plans"][name], old["plans"][name.split("/")[0] + "/diffuser"]
        diff = float(np.abs(plans - ref).max())
        print(f"| {name} | {len(plans)} | {diff:.3g} | {'yes' if np.array_equal(plans, ref) else 'no'} | "
              f"{float(np.abs(plans - unguided).max()):.3g} |")


def signatures(side: str) -> None:
    import inspect

    if side == "old":
        from ltldog.experiments import avoid_table as at, ltl_table as lt, maze_planning as mp, regressor as vm
        fns = {"plan": mp.plan, "method_guides": lt.method_guides, "maze_trials": lt.maze_trials,
               "avoid_trials": at.avoid_trials, "_train_value_model": vm._train_value_model,
               "ensure_regressor / ensure_value_model": vm.ensure_regressor}
    else:
        from ltldog.experiments import avoid_table as at, ltl_table as lt, methods as me, planner as pl
        from ltldog.experiments import value_model as vm
        fns = {"plan": pl.Planner.plan, "method_guides": me.method_guides, "maze_trials": lt.maze_trials,
               "avoid_trials": at.avoid_trials, "_train_value_model": vm._train_value_model,
               "ensure_regressor / ensure_value_model": vm.ensure_value_model}
    for name, fn in fns.items():
        print(f"| {name} | {len([p for p in inspect.signature(fn).parameters if p != 'self'])} |")


if __name__ == "__main__":
    if sys.argv[1] == "signatures":
        signatures(sys.argv[2])
    else:
        (old_side if sys.argv[1] == "old" else new_side)(sys.argv[2])
