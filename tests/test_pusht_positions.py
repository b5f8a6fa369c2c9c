"""`ltldog_r_positions` on PushT: the position model's shapes and fit, its training through the
cache, and a guide whose value is the exact soft value of the formula over its predictions."""
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from torch import nn

from ltldog.data.pusht import load_demos
from ltldog.data.pusht_windows import PolicyWindows
from ltldog.envs import pusht
from ltldog.experiments import pusht_positions
from ltldog.experiments.configs import LearnedGuidanceConfig, as_data
from ltldog.experiments.profiles import get_profile
from ltldog.ltl import evaluate, parse
from ltldog.models.conditional_unet import ConditionalUnet1D


def tiny_model(horizon_steps: int = 16) -> pusht_positions.PushTPositionModel:
    torch.manual_seed(0)
    net = ConditionalUnet1D(action_dim=2, global_cond_dim=40, down_dims=(16, 32), step_embed_dim=16)
    return pusht_positions.PushTPositionModel(net, horizon_steps)


def test_the_model_reads_actions_step_and_observations():
    model = tiny_model()
    x, t, obs = torch.randn(3, 16, 2), torch.tensor([0, 5, 9]), torch.randn(3, 40)
    out = model(x, t, obs)
    assert out.shape == (3, 16, 2)
    for changed in ((x + 1, t, obs), (x, t + 3, obs), (x, t, obs + 1)):
        assert not torch.allclose(model(*changed), out)


def test_a_tiny_model_fits_a_few_windows_agent_positions():
    windows = PolicyWindows(load_demos(), 16, 2, 8)
    index = np.arange(0, len(windows), len(windows) // 8)[:8]
    actions, condition = windows.batch(index)
    positions = torch.from_numpy(windows.normalizer["action"].normalize(windows.agent_xy(index)).astype(np.float32))
    model = tiny_model()
    batch = (actions, condition, positions)
    generator = torch.Generator().manual_seed(0)
    first = model.loss(batch, torch.Generator().manual_seed(1)).item()
    optimiser = torch.optim.Adam(model.parameters(), 3e-3)
    for _ in range(150):
        loss = model.loss(batch, generator)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    assert model.loss(batch, torch.Generator().manual_seed(1)).item() < first / 5


class Identity(nn.Module):
    def forward(self, x, t, condition):
        return x


def test_the_guide_ascends_the_exact_value_of_the_predicted_positions():
    """With a model that predicts the positions to be the planned targets, the guide's value is
    LTLDoG-S's and each pass raises it for the rows still unsatisfied."""
    from ltldog.data.windows import Normalizer

    action = Normalizer.fit(np.array([[0.0, 0.0], [512.0, 512.0]]), {"action": slice(0, 2)})["action"]
    model = pusht_positions.PushTPositionModel(Identity(), 16)
    formulas = [parse("F p0"), parse("G !p1 & F p2")]
    settings = LearnedGuidanceConfig(scale=0.001, n_guide_steps=1, t_stopgrad=0)  # a small step: first order
    guide = pusht_positions.PositionValueGuide(model, formulas, action, settings)
    diffusion = SimpleNamespace(model=SimpleNamespace(condition=torch.zeros(2, 40)), action_dim=2)  # a bound policy
    x = torch.randn(2, 16, 2, generator=torch.Generator().manual_seed(0)) * 0.3
    value = guide.value_fn(diffusion)
    rows, steps = torch.arange(2), torch.full((2,), 5)
    expected = evaluate(formulas, pusht.label(action.unnormalize(x, clip=False)), list(pusht_positions.PROPS),
                        temperature=1e-3)
    torch.testing.assert_close(value(x, steps, rows), expected)
    assert (expected <= 0).all()  # both rows start unsatisfied, so the guide moves both
    moved = guide.before_step(diffusion, x, 5, {})
    assert (value(moved, steps, rows) > expected).all()


def test_the_positions_model_trains_once_through_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    spec = pusht_positions.pusht_position_spec(get_profile("smoke"), "h16")
    pusht_positions.ensure_pusht_positions(spec, progress=False)
    saved = torch.load(pusht_positions.pusht_positions_folder(spec)[0] / "model.pt", weights_only=True)
    assert len(saved["losses"]) == spec.train.steps and saved["held_out_losses"]
    monkeypatch.setattr(pusht_positions, "_train", lambda *a, **k: pytest.fail("trained twice"))
    pusht_positions.ensure_pusht_positions(spec, progress=False)


def test_the_method_is_its_own_keyed_variant_and_closes_the_loop():
    from ltldog.experiments import pusht_ltl

    smoke, (formulas, _) = get_profile("smoke"), pusht_ltl.temporal_formulas()
    positions = pusht_ltl.pusht_guidance("ltldog_r_positions", smoke, "h192", formulas)
    assert isinstance(positions, pusht_ltl.PushTPositions)
    assert "formulas" not in str(as_data(positions.positions))  # one model serves every formula
    assert pusht_ltl.pusht_guidance("ltldog_r_positions_replan", smoke, "h192", formulas).guidance == positions
    with pytest.raises(ValueError, match="no settings for PushT task 'h16'"):
        pusht_ltl.pusht_guidance("ltldog_r_positions", smoke, "h16", formulas)
