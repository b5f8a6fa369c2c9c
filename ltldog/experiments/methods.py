"""Methods: what each compared method is, the guidance settings it resolves to, its guides.

A `Method` names how it guides. `guidance(method, profile, task, seed)` resolves it against a
profile into one frozen config holding exactly what its guide reads (for learned guidance,
the value model's whole spec too); trial caches hash that config, so retuning one method
leaves the others' cached trials valid and no list of fields is kept by hand.
`method_guides(guidance, planner, formulas)` turns it into the guide and refiner factories
that `Planner.plan` takes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import torch

from ..guidance import CBFGuide, PosteriorGuide, refine, square_barrier
from ..ltl import Formula, check, evaluate
from ..ltl.compose import atoms_of
from .configs import CBFConfig, LearnedGuidanceConfig
from .planner import GuideFactory, Planner, RefinerFactory, Selection
from .profiles import Profile
from .value_model import (Task, ValueModelSpec, clean_value_fn, ensure_value_model, learned_guides,
                          value_model_spec)


@dataclass(frozen=True)
class Method:
    """`guide`: None (unguided), "posterior" (LTLDoG-S), "regressor" (LTLDoG-R), "classifier"
    (binary classifier guidance) or "cbf" (SafeDiffuser); the rest are named variants."""
    name: str
    guide: str | None = None
    semantics: str = "ltlf"  # LTLDoG-S's evaluator: "ltlf" or the authors' "dtl"
    recompute: bool = False  # LTLDoG-S: recompute the gradient per repeat (the project's variant)
    refine: bool = False  # LTLDoG-S, then refine the failing plans (the project's variant)
    pool: str | None = None  # LTLDoG-R: the value net's pooling; None: the profile's
    graph_form: str | None = None  # LTLDoG-R: the form formulas reach the encoder in; None: the profile's
    replan: bool = False  # executed closed loop, replanning with the progressed formula (profile.replan)
    trace: str = "knots"  # LTLDoG-S: what the value reads (Planner.formula_value); past knots, to posterior.trace_margin
    through_denoiser: bool = False  # LTLDoG-R: the value model reads the predicted clean plan (the project's variant)
    select: bool = False  # LTLDoG-S: best of posterior.candidates plans by their predicted execution (the project's)
    compositional: bool = False  # LTLDoG-R: the value model learns the formulas' temporal atoms, read exactly combined


METHODS = {m.name: m for m in (
    Method("diffuser"),
    Method("ltldog_s", "posterior"),
    Method("ltldog_r", "regressor"),
    Method("classifier", "classifier"),
    Method("safediffuser", "cbf"),
    Method("ltldog_s_dtl", "posterior", semantics="dtl"),  # the authors' evaluator
    Method("ltldog_s_recompute", "posterior", recompute=True),
    Method("ltldog_s_refine", "posterior", refine=True),
    Method("ltldog_r_meanpool", "regressor", pool="mean"),  # value net pools by mean only
    Method("ltldog_r_flatten", "regressor", pool="flatten"),  # the authors' value net: no pooling
    Method("ltldog_s_replan", "posterior", recompute=True, replan=True),  # closed loop (not in the paper)
    Method("ltldog_r_replan", "regressor", replan=True),
    Method("ltldog_r_until_form", "regressor", graph_form="until"),  # formulas encoded in Until (not in the paper)
    # LTLDoG-R's value model in LTLDoG-S's posterior form: read at t = 0 on the denoiser's x0 (not in the paper)
    Method("ltldog_r_posterior", "regressor", through_denoiser=True),
    Method("ltldog_r_until_form_posterior", "regressor", graph_form="until", through_denoiser=True),  # both
    # the value model of the formulas' temporal atoms, combined by their exact Boolean skeleton (not in the paper)
    Method("ltldog_r_compositional", "regressor", compositional=True),
    Method("ltldog_r_compositional_posterior", "regressor", compositional=True, through_denoiser=True),
    Method("ltldog_s_path", "posterior", recompute=True, trace="path"),  # the path C1 is given (not in the paper)
    Method("ltldog_s_tracked", "posterior", recompute=True, trace="tracked"),  # what C1 will execute (not in the paper)
    Method("ltldog_s_path_replan", "posterior", recompute=True, trace="path", replan=True),
    Method("ltldog_s_tracked_replan", "posterior", recompute=True, trace="tracked", replan=True),
    # what C1 will execute, the walls' contacts included (not in the paper)
    Method("ltldog_s_tracked_walls", "posterior", recompute=True, trace="tracked_walls"),
    Method("ltldog_s_tracked_walls_replan", "posterior", recompute=True, trace="tracked_walls", replan=True),
    # the tracked guide, the best of several plans kept by the walls model's prediction (not in the paper)
    Method("ltldog_s_tracked_select", "posterior", recompute=True, trace="tracked", select=True),
    Method("ltldog_s_tracked_select_replan", "posterior", recompute=True, trace="tracked", replan=True, select=True),
)}


@dataclass(frozen=True)
class PosteriorGuidance:
    scale: float
    n_guide_steps: int
    t_stopgrad: int
    recompute: bool
    semantics: str
    refine: bool
    trace: str = field(default="knots", metadata={"key": "unless_default"})
    margin: float = field(default=0.0, metadata={"key": "unless_default"})
    candidates: int = field(default=1, metadata={"key": "unless_default"})


@dataclass(frozen=True)
class LearnedGuidance:
    guide: LearnedGuidanceConfig
    value_model: ValueModelSpec
    compositional: bool = field(default=False, metadata={"key": "unless_default"})


@dataclass(frozen=True)
class LearnedPosteriorGuidance:
    """A value model read on the predicted clean plan, its gradient taken through the denoiser
    as LTLDoG-S's (the recomputed variant's settings)."""
    posterior: PosteriorGuidance
    value_model: ValueModelSpec
    compositional: bool = field(default=False, metadata={"key": "unless_default"})


@dataclass(frozen=True)
class CBFGuidance:
    cbf: CBFConfig


Guidance = PosteriorGuidance | LearnedGuidance | LearnedPosteriorGuidance | CBFGuidance | None


def get_method(name: str) -> Method:
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; known: {sorted(METHODS)}")
    return METHODS[name]


def guidance(method: str, profile: Profile, task: Task, seed: int = 0) -> Guidance:
    """The settings `method` guides with on `task` under `profile` (None: unguided)."""
    m = get_method(method)
    if m.guide is None:
        return None
    if m.guide == "cbf":
        return CBFGuidance(profile.cbf)
    p = profile.posterior
    if m.guide == "posterior":
        return PosteriorGuidance(p.scale_recompute if m.recompute else p.scale, p.n_guide_steps, p.t_stopgrad,
                                 m.recompute, m.semantics, m.refine, m.trace,
                                 0.0 if m.trace == "knots" else p.trace_margin, p.candidates if m.select else 1)
    if m.compositional:  # the value model trains on the training formulas' atoms
        task = Task(task.maze_name, task.regions, tuple(atoms_of(task.train_formulas)))
    spec = value_model_spec(profile, task, m.guide, seed, pool=m.pool, graph_form=m.graph_form)
    if m.through_denoiser:
        return LearnedPosteriorGuidance(PosteriorGuidance(p.scale_recompute, p.n_guide_steps, p.t_stopgrad, True,
                                                          "learned", False), spec, m.compositional)
    return LearnedGuidance(profile.learned, spec, m.compositional)


def method_guides(settings: Guidance, planner: Planner, formulas: Sequence[Formula], *,
                  progress: bool = True) -> tuple[GuideFactory | None, RefinerFactory | None]:
    """(guide factory, refiner factory) for per-row `formulas`; a value model is built (or
    read) through the cache."""
    if settings is None:
        return None, None
    if isinstance(settings, CBFGuidance):
        guide = cbf_guide(planner, settings.cbf)
        return (lambda index: guide), None
    if isinstance(settings, PosteriorGuidance):
        return posterior_guides(planner, formulas, settings), (refiners(planner, formulas) if settings.refine else None)
    model = ensure_value_model(settings.value_model, progress=progress).to(planner.device)
    if isinstance(settings, LearnedPosteriorGuidance):
        return learned_posterior_guides(model, planner.maze, formulas, settings.posterior,
                                        compositional=settings.compositional), None
    return learned_guides(model, planner.maze, formulas, settings.guide, compositional=settings.compositional), None


def method_selection(settings: Guidance, planner: Planner, formulas: Sequence[Formula]) -> Selection | None:
    """The `Planner.plan` selection of a method with several candidates per start (None: one)."""
    if not isinstance(settings, PosteriorGuidance) or settings.candidates <= 1:
        return None
    return Selection(settings.candidates, lambda index: execution_score(planner, [formulas[i] for i in index]))


def execution_score(planner: Planner, formulas: Sequence[Formula]) -> Callable[[torch.Tensor], np.ndarray]:
    """Scores of plans (n, H, 6) by what C1 is predicted to execute (the "tracked_walls" trace):
    in (1, 2) where that trace satisfies its row's formula (exact LTLf), in (0, 1) where not;
    within each, increasing with the trace's soft formula value."""
    props = list(planner.maze.regions)

    def score(x: torch.Tensor) -> np.ndarray:
        with torch.no_grad():  # one trace read both ways (formula_value's temperature)
            margins = planner.maze.label(planner.trace(x, "tracked_walls"))
            soft = evaluate(list(formulas), margins, props, temperature=1e-3).double().cpu().numpy()
        return check(list(formulas), margins.cpu().numpy() > 0, props).astype(float) + 0.5 + np.arctan(soft) / np.pi
    return score


def posterior_guides(planner: Planner, formulas: Sequence[Formula], settings: PosteriorGuidance) -> GuideFactory:
    """LTLDoG-S guides for per-row formulas."""
    def make(index: np.ndarray) -> PosteriorGuide:
        value = planner.formula_value([formulas[i] for i in index], semantics=settings.semantics, trace=settings.trace)
        return PosteriorGuide(value, scale=settings.scale, n_guide_steps=settings.n_guide_steps,
                              t_stopgrad=settings.t_stopgrad, recompute=settings.recompute, margin=settings.margin)
    return make


def learned_posterior_guides(model, maze, formulas: Sequence[Formula], settings: PosteriorGuidance, *,
                             compositional: bool = False) -> GuideFactory:
    """`PosteriorGuide`s whose value is the value model's at t = 0 on the predicted clean plan."""
    def make(index: np.ndarray) -> PosteriorGuide:
        return PosteriorGuide(clean_value_fn(model, [formulas[i] for i in index], list(maze.regions),
                                             compositional=compositional),
                              scale=settings.scale, n_guide_steps=settings.n_guide_steps,
                              t_stopgrad=settings.t_stopgrad, recompute=settings.recompute)
    return make


def refiners(planner: Planner, formulas: Sequence[Formula]) -> RefinerFactory:
    """Refine each row's plan under its own formula, steps bounded by the training windows'."""
    if planner.max_knot_step is None:
        raise ValueError("refinement needs the planner's max_knot_step (stored with models trained since schema 2)")

    def make(index: np.ndarray):
        value = planner.formula_value([formulas[i] for i in index])
        return lambda x, cond: refine(x, value, cond, action_dim=planner.diffusion.action_dim,
                                      max_step=planner.max_knot_step)
    return make


def cbf_guide(planner: Planner, config: CBFConfig = CBFConfig()) -> CBFGuide:
    """SafeDiffuser (RoS) with one superellipse barrier around each of the maze's regions."""
    barriers = [square_barrier(r.centre, r.half_size, config.power) for r in planner.maze.regions.values()]
    return CBFGuide(barriers, planner.normalizer["position"], pos=planner.normalizer.fields["position"],
                    k=config.k, margin=config.margin)


__all__ = ["METHODS", "Method", "Guidance", "guidance", "method_guides", "method_selection", "execution_score", "get_method", "cbf_guide"]
