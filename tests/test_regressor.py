import torch

from ltldog.ltl import batch_graphs, parse, vocabulary
from ltldog.models.regressor import FormulaEncoder, RelationalConv, ValueNet

P6 = [f"p{i}" for i in range(6)]


def test_relational_conv_sums_messages_per_relation():
    conv = RelationalConv(2, 3, n_relations=2)
    h = torch.randn(3, 2)
    edges = torch.tensor([[1, 2, 2], [0, 0, 1]])
    types = torch.tensor([0, 1, 1])
    out = conv(h, edges, types)
    want = conv.self_loop(h)
    want[0] += h[1] @ conv.weight[0] + h[2] @ conv.weight[1]
    want[1] += h[2] @ conv.weight[1]
    torch.testing.assert_close(out, want)


def test_formula_encoder_on_a_batch_of_different_shapes():
    fs = [parse("!p1 U p4"), parse("!p3 U (p5 & (!p2 U p0))"), parse("G !p0"), parse("!p1 U p4")]
    enc = FormulaEncoder(n_features=len(vocabulary(P6)))
    emb = enc(batch_graphs(fs, P6))
    assert emb.shape == (4, 32)
    torch.testing.assert_close(emb[0], emb[3])  # the same formula, the same embedding
    assert not torch.allclose(emb[0], emb[1])
    # each formula's embedding depends only on its own graph
    torch.testing.assert_close(enc(batch_graphs(fs[1:2], P6))[0], emb[1])
    swapped = enc(batch_graphs([parse("!p4 U p1")], P6))[0]
    assert not torch.allclose(swapped, emb[0])  # operand order matters (ARG1 vs ARG2)


def test_value_net_shapes_and_size():
    net = ValueNet(transition_dim=6, n_formula_features=len(vocabulary(P6)))
    x, t, f = torch.randn(5, 64, 6), torch.randint(0, 64, (5,)), torch.randn(5, 32)
    assert net(x, t, f).shape == (5,)
    n = sum(p.numel() for p in net.parameters())
    assert n < 3_000_000  # the authors' head alone is about 135M at H = 512
