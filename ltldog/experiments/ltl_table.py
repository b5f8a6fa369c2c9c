"""Maze2d LTL tables (Tables III and VI, the horizon figure): methods x formula sets x trials.

`maze_trials` plans every (formula, trial) of a maze's training and held-out formulas with
each method, rolls the plans out and returns one row per trial; each (method, formula set,
shard) is cached under `artifacts/trials/`, so an interrupted table resumes and shards
computed by separate processes (`shard=(k, n)`: formulas k, k + n, ...) merge into one
table. `table` aggregates trial rows into the tidy schema of DESIGN.md.
"""
from __future__ import annotations

import dataclasses
from typing import Sequence

import pandas as pd

from ..data.windows import WindowDataset
from ..envs import maze2d
from ..ltl import formula_set, split
from ..paths import artifacts
from . import maze_planning as mp
from .artifacts import config_hash, ensure_dataset
from .planner import ensure_model, model_config
from .profiles import Profile
from .regressor import ensure_regressor, learned_guides
from .trials import cached_trials, group_rows, metric_names, repeat_trials, trial_metrics

# Each method: how it guides. The first three are the paper's; the rest are named variants.
METHODS = {
    "diffuser": {},
    "ltldog_s": {"guide": "posterior"},
    "ltldog_r": {"guide": "regressor"},
    "classifier": {"guide": "classifier"},
    "ltldog_s_dtl": {"guide": "posterior", "semantics": "dtl"},  # the authors' evaluator
    "ltldog_s_recompute": {"guide": "posterior", "recompute": True},
    "ltldog_s_refine": {"guide": "posterior", "refine": True},
    "ltldog_r_meanpool": {"guide": "regressor", "pool": "mean"},  # value net pools by mean only
    "ltldog_r_flatten": {"guide": "regressor", "pool": "flatten"},  # the authors' value net: no pooling
}
PAPER_METHODS = ("diffuser", "ltldog_s", "ltldog_r")
TRIAL_COLUMNS = ("env", "method", "formulas", "formula", "trial", *metric_names())


def formula_sets(profile: Profile, maze: maze2d.Maze, seed: int = 0) -> dict[str, list]:
    """The seeded Until_1_2_1_1 set over the maze's regions: first 80% "train", rest "test"."""
    train, test = split(formula_set("Until_1_2_1_1", list(maze.regions), profile.eval_formulas, seed=seed))
    return {"train": train, "test": test}


def method_guides(method: str, profile: Profile, maze, name: str, normalizer, per_row, train_formulas,
                  seed: int, device: str = "cpu", regions: str = "ltl"):
    """(guide factory, refiner factory) of `method` for the per-row formulas; a value model is
    trained on `train_formulas` over the maze's `regions` ("ltl" or "avoid")."""
    spec = METHODS[method]
    kind = spec.get("guide")
    if kind is None:
        return None, None
    if kind == "posterior":
        scale = profile.guide_scale_recompute if spec.get("recompute") else profile.guide_scale
        guide = mp.posterior_guides(maze, normalizer, per_row, scale=scale,
                                    n_guide_steps=profile.guide_steps,
                                    t_stopgrad=profile.guide_t_stopgrad,
                                    recompute=spec.get("recompute", False),
                                    semantics=spec.get("semantics", "ltlf"))
        refiner = None
        if spec.get("refine"):
            windows = WindowDataset(ensure_dataset(profile, name, seed, progress=False), maze,
                                    profile.knots(name), profile.stride)
            refiner = mp.refiners(maze, normalizer, per_row, max_step=mp.max_knot_step(windows))
        return guide, refiner
    model = ensure_regressor(profile, name, train_formulas, seed, kind=kind, regions=regions,
                             pool=spec.get("pool")).to(device)
    return learned_guides(model, maze, per_row, scale=profile.regressor_guide_scale,
                          n_guide_steps=profile.guide_steps, t_stopgrad=profile.guide_t_stopgrad), None


def maze_profile(profile: Profile, name: str, method: str) -> dict:
    """The profile's fields as they bear on `method`'s trials on maze `name`: per-maze entries
    of the other mazes, the default evaluation sizes (the trial count is keyed on its own) and
    the guidance settings of other methods dropped, so that retuning one method or resizing
    one maze leaves the other cached trials valid."""
    drop = set(_EVAL_SIZES) | (_GUIDANCE_FIELDS - guidance_fields(method))
    return {key: value[name] if isinstance(value, dict) else value
            for key, value in dataclasses.asdict(profile).items() if key not in drop}


_EVAL_SIZES = ("eval_starts", "eval_trials", "avoid_groups", "avoid_group_size")
_GUIDANCE_FIELDS = {"guide_scale", "guide_scale_recompute", "guide_steps", "guide_t_stopgrad",
                    "regressor_guide_scale", "regressor_windows", "regressor_lr", "regressor_train_steps",
                    "value_pool"}


def guidance_fields(method: str) -> set[str]:
    """The profile's guidance fields that `method` reads."""
    spec = METHODS[method]
    if spec.get("guide") is None:
        return set()
    if spec["guide"] == "posterior":
        return {"guide_steps", "guide_t_stopgrad", "guide_scale_recompute" if spec.get("recompute") else "guide_scale"}
    value = {"guide_steps", "guide_t_stopgrad", "regressor_guide_scale", "regressor_windows", "regressor_lr",
             "regressor_train_steps"}
    return value if "pool" in spec else value | {"value_pool"}  # a method's own pool overrides the profile's


def trial_config(profile: Profile, name: str, method: str, set_name: str, *, n_trials: int,
                 shard: tuple[int, int], controller: str, seed: int) -> dict:
    """What a cached trial file depends on (its name carries the hash)."""
    return {"model": model_config(profile, name, seed), "method": METHODS[method],
            "profile": maze_profile(profile, name, method), "set": set_name, "n_trials": n_trials,
            "shard": list(shard), "controller": controller, "seed": seed}


def maze_trials(profile: Profile, name: str, methods: Sequence[str] = PAPER_METHODS, *, seed: int = 0,
                n_trials: int | None = None, formulas: Sequence[str] = ("train", "test"),
                shard: tuple[int, int] = (0, 1), controller: str = "C1",
                progress: bool = True, device: str = "cpu") -> pd.DataFrame:
    """One row per trial: env, method, formulas, formula, trial and the metrics of
    `trials.trial_metrics`, for every method and formula set, from the same random starts.
    Plans are sampled on `device`; it is not part of the cache key."""
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ValueError(f"unknown methods {unknown}; known: {sorted(METHODS)}")
    k, n_shards = shard
    if not 0 <= k < n_shards:
        raise ValueError(f"shard must be (k, n) with 0 <= k < n, got {shard}")
    n_trials = n_trials or profile.eval_trials
    maze = maze2d.make(name)
    sets = formula_sets(profile, maze, seed)
    diffusion, normalizer = ensure_model(profile, name, seed, progress=progress)
    frames = []
    for method in methods:
        for set_name in formulas:
            config = trial_config(profile, name, method, set_name, n_trials=n_trials, shard=shard,
                                  controller=controller, seed=seed)
            path = artifacts() / "trials" / f"{name}-{method}-{set_name}-{k}of{n_shards}-{config_hash(config)}.csv"
            chosen = sets[set_name][k::n_shards]

            def make(method=method, set_name=set_name, chosen=chosen) -> pd.DataFrame:
                per_row, trial = repeat_trials(chosen, n_trials)
                starts = mp.random_starts(maze, len(per_row), seed=seed + 2 + 1000 * k)
                guide, refiner = method_guides(method, profile, maze, name, normalizer, per_row, sets["train"],
                                               seed, device)
                plans = mp.plan(diffusion, normalizer, maze, starts, guide=guide, refiner=refiner,
                                n_steps=profile.sampling_steps, seed=seed + k, progress=progress,
                                desc=f"{name} {method} {set_name}", device=device)
                metrics = trial_metrics(maze, plans, per_row, controller=controller, stride=profile.stride,
                                        progress=progress)
                return pd.DataFrame({"env": name, "method": method, "formulas": set_name,
                                     "formula": [str(f) for f in per_row], "trial": trial, **metrics})

            frames.append(cached_trials(path, make, n_rows=len(chosen) * n_trials, columns=TRIAL_COLUMNS,
                                        rebuild=f"rerun the notebook that asked for it (e.g. make table3 "
                                                f"PROFILE={profile.name}); its trials are recomputed"))
    return pd.concat(frames, ignore_index=True)


def table(trials: pd.DataFrame, by: Sequence[str] = ("env", "method", "formulas")) -> pd.DataFrame:
    """Tidy table rows (env, method, formulas, metric, mean, std, n_groups, then any further
    `by` columns such as `controller`) from trial rows: per `by` group, each group of the
    protocol = one trial of every formula (the `trial` column)."""
    by = list(by)
    metrics = [c for c in trials.columns if c not in (*by, "formula", "trial")]
    rows = []
    for keys, part in trials.groupby(by, sort=False):
        values = {m: part[m].to_numpy() for m in metrics}
        rows += group_rows(values, part["trial"].to_numpy(), **dict(zip(by, keys)))
    tidy = ["env", "method", "formulas", "metric", "mean", "std", "n_groups"]
    out = pd.DataFrame(rows)
    return out[tidy + [c for c in out.columns if c not in tidy]]
