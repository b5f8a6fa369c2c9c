import pytest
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


def test_meanmax_pooling_sees_a_brief_event_that_the_mean_dilutes():
    from ltldog.models.regressor import TrajectoryEncoder

    torch.manual_seed(0)
    enc = TrajectoryEncoder(transition_dim=6, dim=8, dim_mults=(1, 2), pool="meanmax").eval()
    assert enc.out_dim == 2 * 16
    x, t = torch.zeros(2, 64, 6), torch.zeros(2, dtype=torch.long)
    x[1, 30:32, 2] = 5.0  # a two-knot spike
    with torch.no_grad():
        feats, _ = enc(x, t)
        mean_gap = (feats[1, :16] - feats[0, :16]).abs().max()
        max_gap = (feats[1, 16:] - feats[0, 16:]).abs().max()
    assert feats.shape == (2, 32) and max_gap > 2 * mean_gap
    with pytest.raises(ValueError, match="pool must be one of"):
        TrajectoryEncoder(transition_dim=6, pool="sum")


def test_flatten_pooling_keeps_where_an_event_happens():
    """The authors' reduction: the last feature map flattened, so the same spike early or late
    gives different features (a mean over time barely tells them apart)."""
    from ltldog.models.regressor import TrajectoryEncoder

    torch.manual_seed(0)
    enc = TrajectoryEncoder(transition_dim=6, dim=8, dim_mults=(1, 2), pool="flatten", knots=60).eval()
    assert enc.out_dim == 16 * 15  # 60 -> 30 -> 15 knots
    x, t = torch.zeros(2, 60, 6), torch.zeros(2, dtype=torch.long)
    x[0, 5:7, 2], x[1, 50:52, 2] = 5.0, 5.0
    with torch.no_grad():
        feats, _ = enc(x, t)
    assert feats.shape == (2, 240)
    early, late = feats.view(2, 16, 15)
    assert (early - late).abs().max() > 10 * (early.mean(-1) - late.mean(-1)).abs().max()
    with pytest.raises(ValueError, match="built for 60 knots"):
        enc(torch.zeros(1, 64, 6), t[:1])
    with pytest.raises(ValueError, match="needs the trajectory length"):
        TrajectoryEncoder(transition_dim=6, pool="flatten")
