"""Formulas as directed graphs for a relational GNN (LTL2Action's `ast_builder`).

One node per syntax-tree node (repeated subformulas are duplicated, not shared); node 0 of
each formula is its root. Node features are one-hot over `vocabulary(props)`: the operators,
then `true`/`false`, then the propositions. Edges run child -> parent (operand to operator)
plus a self loop on every node, with 4 relation types (LTL2Action's edge types):

    SELF = 0 (self loop), ARG = 1 (operand of a unary operator),
    ARG1 = 2 (left operand), ARG2 = 3 (right operand).

The authors' 22-dim features are 7 operators + 15 terminal slots; here the 11 operators of
`ltldog.ltl` + 2 constants + one slot per proposition (so 19 for p0..p5).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch

from .syntax import Binary, Const, Formula, Prop, Unary
from .tuples import TUPLE_NAMES

SELF, ARG, ARG1, ARG2 = 0, 1, 2, 3
N_RELATIONS = 4
OPERATORS = tuple(TUPLE_NAMES.values())


def vocabulary(props: Sequence[str]) -> tuple[str, ...]:
    """Names of the one-hot feature columns."""
    return OPERATORS + ("True", "False") + tuple(props)


@dataclass(frozen=True)
class FormulaGraph:
    """A batch of formula graphs; N nodes, E edges, G formulas."""

    x: torch.Tensor  # (N, features) one-hot node features
    edge_index: torch.Tensor  # (2, E) long: row 0 source (child), row 1 target (parent)
    edge_type: torch.Tensor  # (E,) long in [0, 4)
    root: torch.Tensor  # (G,) long: node index of each formula's root
    node_formula: torch.Tensor  # (N,) long: which formula each node belongs to

    @property
    def num_formulas(self) -> int:
        return int(self.root.shape[0])

    def to(self, device: torch.device | str) -> "FormulaGraph":
        return FormulaGraph(*(t.to(device) for t in
                              (self.x, self.edge_index, self.edge_type, self.root, self.node_formula)))


def _nodes_and_edges(f: Formula, column_of: dict[str, int]):
    """Pre-order node feature columns and (child, parent, relation) edges, root = 0."""
    columns: list[int] = []
    edges: list[tuple[int, int, int]] = []

    def visit(g: Formula) -> int:
        me = len(columns)
        if isinstance(g, Prop):
            if g.name not in column_of:
                raise ValueError(f"unknown proposition {g.name!r} in {str(f)!r}")
            columns.append(column_of[g.name])
        elif isinstance(g, Const):
            columns.append(column_of["True" if g.value else "False"])
        else:
            columns.append(column_of[TUPLE_NAMES[type(g)]])
        edges.append((me, me, SELF))
        if isinstance(g, Unary):
            edges.append((visit(g.arg), me, ARG))
        elif isinstance(g, Binary):
            edges.append((visit(g.left), me, ARG1))
            edges.append((visit(g.right), me, ARG2))
        return me

    visit(f)
    return columns, edges


def batch_graphs(formulas: Sequence[Formula], props: Sequence[str]) -> FormulaGraph:
    """One disjoint-union graph of `formulas`, node indices offset per formula."""
    vocab = vocabulary(props)
    column_of = {name: i for i, name in enumerate(vocab)}
    cols, src, dst, rel, roots, owner = [], [], [], [], [], []
    for g, f in enumerate(formulas):
        c, e = _nodes_and_edges(f, column_of)
        offset = len(cols)
        roots.append(offset)
        cols.extend(c)
        owner.extend([g] * len(c))
        for child, parent, r in e:
            src.append(child + offset)
            dst.append(parent + offset)
            rel.append(r)
    x = torch.zeros(len(cols), len(vocab))
    x[torch.arange(len(cols)), torch.tensor(cols, dtype=torch.long)] = 1.0
    return FormulaGraph(
        x=x,
        edge_index=torch.tensor([src, dst], dtype=torch.long).reshape(2, -1),
        edge_type=torch.tensor(rel, dtype=torch.long),
        root=torch.tensor(roots, dtype=torch.long),
        node_formula=torch.tensor(owner, dtype=torch.long),
    )


def to_graph(formula: Formula, props: Sequence[str]) -> FormulaGraph:
    """The graph of one formula (a batch of one)."""
    return batch_graphs([formula], props)
