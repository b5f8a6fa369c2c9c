"""LTLf formulas as data: syntax, parsing, exact checking, differentiable evaluation,
sampling formula sets and formula graphs for a relational GNN."""
from .check import check
from .dtl import SEMANTICS, evaluate
from .graph import FormulaGraph, batch_graphs, to_graph, vocabulary
from .parse import FormulaSyntaxError, parse
from .progress import at_end, holds, progress, progress_step, verdict
from .sample import authors_formulas, formula_set, get_sampler, split
from .syntax import (
    Always, And, Const, Eventually, Formula, Iff, Implies, Next, Not, Or, Prop, Release, Until,
    WeakUntil,
)
from .tuples import from_tuple, to_tuple

__all__ = [
    "Always", "And", "Const", "Eventually", "Formula", "FormulaGraph", "FormulaSyntaxError",
    "Iff", "Implies", "Next", "Not", "Or", "Prop", "Release", "SEMANTICS", "Until", "WeakUntil",
    "at_end", "authors_formulas", "batch_graphs", "check", "evaluate", "formula_set", "from_tuple", "get_sampler",
    "holds", "parse", "progress", "progress_step", "split", "to_graph", "to_tuple", "verdict", "vocabulary",
]
