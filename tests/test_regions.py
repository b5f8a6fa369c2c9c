import numpy as np
import pytest
import torch

from ltldog.envs.regions import Circle, Square, label


def test_margins_are_positive_strictly_inside_and_stack_in_order():
    sq, disc = Square("a", (0.0, 0.0), 0.5), Circle((2.0, 0.0), 1.0)
    xy = torch.tensor([[0.0, 0.0], [0.5, 0.0], [2.0, 0.5], [3.0, 0.0]])
    m = label(xy, [sq, disc])
    assert m.shape == (4, 2)
    assert torch.allclose(m[:, 0], torch.tensor([0.5, 0.0, -1.5, -2.5]))
    assert torch.allclose(m[:, 1], torch.tensor([-1.0, -0.5, 0.5, 0.0]))
    assert torch.equal(label(xy, {"a": sq, "b": disc}), m)


def test_label_is_differentiable_and_accepts_integer_arrays():
    xy = torch.tensor([[0.2, 0.1]], requires_grad=True)
    label(xy, [Square("a", (0.0, 0.0), 0.5)]).sum().backward()
    assert torch.allclose(xy.grad, torch.tensor([[-1.0, 0.0]]))
    assert label(np.array([[1, 1]]), [Circle((0.0, 0.0), 1.0)]).is_floating_point()


def test_label_rejects_bad_positions_and_empty_region_lists():
    with pytest.raises(ValueError, match=r"\(\.\.\., 2\)"):
        label(torch.zeros(3, 3), [Circle((0.0, 0.0), 1.0)])
    with pytest.raises(ValueError, match="at least one region"):
        label(torch.zeros(3, 2), [])
