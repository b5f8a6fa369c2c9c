"""Does LTLDoG-R guide towards formula shapes it never saw? The shape-generalisation protocol.

LTLDoG-R is trained and tested in the paper on instances of one template (Until_1_2_1_1), so
"held out" means other propositions in the same shape. Here (the profile's
`GeneralisationConfig`) its value model trains on a mixture of shapes (`ltldog.ltl.shapes`)
and is tested on shapes held out from training, beside other instances of the training shapes
and the Table III formulas; Diffuser, LTLDoG-S and the Table III value model (trained on the
Until template only) plan the same starts with the same noise.

`shape_sets(profile, maze)` gives the training mixture and the evaluation sets;
`generalisation_trials(run, maze_name)` one row per trial (`ltl_table.maze_trials`, cached),
`method` naming what guided it:

    diffuser               unguided
    ltldog_s_recompute     LTLDoG-S, the project's recomputed-gradient variant
    ltldog_r_template      LTLDoG-R trained on the Table III training formulas (one template)
    ltldog_r               LTLDoG-R trained on the training shapes' mixture
    ltldog_r_until_form    the same mixture, formulas encoded in Until (`shapes.until_form`)
    ltldog_r_posterior     the mixture's value model read on the denoiser's clean plan (LTLDoG-S's form;
                           an option: `methods=[..., "ltldog_r_posterior"]`)
    ltldog_r_until_form_posterior   the Until-form model in that form (an option too)
    ltldog_r_compositional  a value model of the mixture's temporal atoms, each formula read as the exact
                           Boolean combination of its atoms' values (`ltldog.ltl.compose`; an option)
    ltldog_r_compositional_posterior   that model in the posterior form (an option)
"""
from __future__ import annotations

from typing import Sequence

import pandas as pd

from ..envs.maze2d import Maze
from ..ltl import Formula
from ..ltl.shapes import shape_set
from . import seeds
from .ltl_table import evaluation_formulas, maze_trials
from .profiles import Profile
from .run import Run
from .value_model import Task

METHODS = ("diffuser", "ltldog_s_recompute", "ltldog_r_template", "ltldog_r", "ltldog_r_until_form",
           "ltldog_r_compositional", "ltldog_r_compositional_posterior")
MIXTURE_METHODS = ("ltldog_r", "ltldog_r_until_form", "ltldog_r_posterior", "ltldog_r_until_form_posterior",
                   "ltldog_r_compositional", "ltldog_r_compositional_posterior")  # guided by the shape mixture's models


# The protocol's value models train in fp32: on a CPU without bf16 instructions a `laptop` value
# model trains 13-19x slower under bf16 autocast (benchmarks/README.md), and the protocol's
# variants were measured over several value-model seeds in fp32 (docs/generalisation.md).
VALUE_TRAIN = {"bf16": False}


def protocol_profile(profile: Profile) -> Profile:
    """The profile the protocol's value models and trials are keyed by (`VALUE_TRAIN` applied)."""
    return profile.override(value_train=VALUE_TRAIN)


def shape_sets(profile: Profile, maze: Maze, seed: int = 0) -> tuple[list[Formula], dict[str, list[Formula]]]:
    """(the training mixture, {set name: formulas}): sets "train:SHAPE" (instances of a training
    shape outside the mixture) and "held_out:SHAPE" (a shape the mixture lacks)."""
    config, props = profile.generalisation, list(maze.regions)
    mixture, sets = [], {}
    for shape in config.train_shapes:
        drawn = shape_set(shape, props, config.train_per_shape + config.test_per_shape,
                          seed=seeds.stream(seed, "formulas", "shape", shape, maze.name))
        mixture += drawn[: config.train_per_shape]
        sets[f"train:{shape}"] = drawn[config.train_per_shape:]
    for shape in config.test_shapes:
        sets[f"held_out:{shape}"] = shape_set(shape, props, config.test_per_shape,
                                              seed=seeds.stream(seed, "formulas", "shape", shape, maze.name))
    return mixture, sets


def mixture_task(profile: Profile, maze: Maze, seed: int = 0) -> Task:
    """The value-model task of the training mixture (`shape_sets`' first part)."""
    return Task(maze.name, "ltl", tuple(shape_sets(profile, maze, seed)[0]))


def generalisation_trials(run: Run, maze_name: str, methods: Sequence[str] = METHODS, *,
                          table3_sets: bool = True) -> pd.DataFrame:
    """Trial rows of `methods` on the shape sets (and, with `table3_sets`, the mixture-trained
    value models and the template one on the profile's Table III sets "train" / "test"), under
    `protocol_profile`."""
    run = run.with_profile(protocol_profile(run.profile))
    planner = run.planner(maze_name)
    sets = shape_sets(run.profile, planner.maze, run.seed)[1]
    mixed = mixture_task(run.profile, planner.maze, run.seed)
    template = Task(maze_name, "ltl", tuple(evaluation_formulas(run.profile, planner.maze, run.seed)["train"]))
    n_trials = run.profile.generalisation.trials
    frames = []
    for method in methods:
        task, name = (template, "ltldog_r") if method == "ltldog_r_template" else (mixed, method)
        frames.append(maze_trials(run, maze_name, [name], n_trials=n_trials, sets=sets, task=task)
                      .assign(method=method))
        if table3_sets and (method in MIXTURE_METHODS or method == "ltldog_r_template"):
            frames.append(maze_trials(run, maze_name, [name], n_trials=n_trials, task=task).assign(method=method))
    return pd.concat(frames, ignore_index=True)


def shape_of(set_name: str) -> str:
    """The shape of a set name ("held_out:reach_avoid" -> "reach_avoid"; "train" / "test":
    the Table III template)."""
    return set_name.split(":", 1)[1] if ":" in set_name else "until (Table III)"


__all__ = ["METHODS", "MIXTURE_METHODS", "VALUE_TRAIN", "generalisation_trials", "mixture_task", "protocol_profile",
           "shape_of", "shape_sets"]
