"""The project's Mish against torch's: values and gradients to float32 rounding over the whole
range (saturated ends included), float64 gradcheck, the no-grad path, bf16 and float16, and the
shipped weights' networks unchanged (a drop-in: no parameters)."""
import pytest
import torch
from torch import nn

from ltldog.models.helpers import Mish, mish
from ltldog.models.temporal import TemporalUnet


def test_values_and_gradients_match_torch_over_the_whole_range():
    x = torch.cat([torch.linspace(-60, 60, 100_001), torch.tensor([-1e4, -88.0, 0.0, 20.0, 20.5, 1e4])])
    x.requires_grad_(True)
    ours, theirs = mish(x), nn.functional.mish(x)
    (g_ours,), (g_theirs,) = torch.autograd.grad(ours.sum(), x), torch.autograd.grad(theirs.sum(), x)
    torch.testing.assert_close(ours, theirs, rtol=1e-6, atol=2e-6)
    torch.testing.assert_close(g_ours, g_theirs, rtol=1e-5, atol=5e-6)
    with torch.no_grad():
        torch.testing.assert_close(mish(x), theirs, rtol=1e-6, atol=2e-6)
    assert torch.isfinite(g_ours).all()


def test_the_closed_form_derivative_passes_gradcheck():
    x = torch.linspace(-8, 8, 41, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(mish, (x,))


def test_the_no_grad_path_leaves_its_input_alone():
    x = torch.randn(4, 8, 16)
    kept = x.clone()
    with torch.no_grad():
        mish(x)
    assert torch.equal(x, kept)


@pytest.mark.parametrize("dtype", [torch.bfloat16, torch.float16])
def test_low_precision_stays_finite_and_close(dtype):
    x = torch.linspace(-30, 30, 601).to(dtype)
    out = mish(x)
    assert out.dtype == dtype and torch.isfinite(out).all()
    torch.testing.assert_close(out.float(), nn.functional.mish(x.float()), rtol=2e-2, atol=2e-2)


def test_a_network_with_it_is_the_network_with_torchs():
    torch.manual_seed(0)
    net = TemporalUnet(transition_dim=6, dim=8, dim_mults=(1, 2))
    x, t = torch.randn(3, 16, 6), torch.randint(0, 10, (3,))
    ours = net(x, t)
    for module in list(net.modules()):
        for name, child in module.named_children():
            if isinstance(child, Mish):
                setattr(module, name, nn.Mish())
    torch.testing.assert_close(ours, net(x, t), rtol=1e-5, atol=1e-5)
