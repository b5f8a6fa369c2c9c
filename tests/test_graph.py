import pytest
import torch

from ltldog.ltl import batch_graphs, parse, to_graph, vocabulary
from ltldog.ltl.graph import ARG, ARG1, ARG2, N_RELATIONS, SELF

P6 = [f"p{i}" for i in range(6)]


def test_single_formula_graph():
    g = to_graph(parse("!p1 U p4"), P6)
    vocab = vocabulary(P6)
    names = [vocab[i] for i in g.x.argmax(1).tolist()]
    assert names == ["until", "not", "p1", "p4"]  # pre-order, root first
    assert torch.equal(g.x.sum(1), torch.ones(4))
    edges = set(zip(g.edge_index[0].tolist(), g.edge_index[1].tolist(), g.edge_type.tolist()))
    assert edges == {(0, 0, SELF), (1, 1, SELF), (2, 2, SELF), (3, 3, SELF),
                     (1, 0, ARG1), (2, 1, ARG), (3, 0, ARG2)}  # child -> parent
    assert g.root.tolist() == [0]


def test_batching_offsets_nodes_and_keeps_roots():
    fs = [parse("G p0"), parse("!p3 U (p5 & (!p2 U p0))"), parse("true")]
    g = batch_graphs(fs, P6)
    sizes = [2, 9, 1]
    assert g.num_formulas == 3 and g.x.shape == (sum(sizes), len(vocabulary(P6)))
    assert g.root.tolist() == [0, 2, 11]
    assert g.node_formula.tolist() == [0] * 2 + [1] * 9 + [2]
    src, dst = g.edge_index
    assert torch.equal(g.node_formula[src], g.node_formula[dst])  # no edge crosses formulas
    assert int(g.edge_type.max()) < N_RELATIONS
    assert (g.edge_type == SELF).sum() == sum(sizes)
    assert ((g.edge_type == ARG1).sum(), (g.edge_type == ARG2).sum()) == (3, 3)


def test_unknown_proposition():
    with pytest.raises(ValueError, match="unknown proposition 'p9'"):
        to_graph(parse("F p9"), P6)
