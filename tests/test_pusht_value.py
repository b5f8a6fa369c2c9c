"""LTLDoG-R on PushT: the value net's shapes and conditioning, targets from the windows' agent
positions, training through the cache, and a guide that runs inside the policy's replans."""
import dataclasses

import numpy as np
import pytest
import torch

from ltldog.data.pusht import load_demos
from ltldog.data.pusht_windows import PolicyWindows
from ltldog.envs import pusht
from ltldog.experiments import pusht_value
from ltldog.experiments.configs import LearnedGuidanceConfig, as_data
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_ltl import avoidance_formulas
from ltldog.ltl import check, parse
from ltldog.models.policy_value import PolicyValueNet


def test_the_value_net_reads_actions_observations_and_formula():
    torch.manual_seed(0)
    net = PolicyValueNet(action_dim=2, global_cond_dim=40, n_formula_features=12, down_dims=(8, 16), step_embed_dim=8,
                         hidden=16)
    x, t, obs, emb = torch.randn(3, 16, 2), torch.tensor([0, 5, 9]), torch.randn(3, 40), torch.randn(3, 32)
    out = net(x, t, obs, emb)
    assert out.shape == (3,)
    for changed in ((x + 1, t, obs, emb), (x, t, obs + 1, emb), (x, t, obs, emb + 1)):
        assert not torch.allclose(net(*changed), out)
    with pytest.raises(ValueError, match="pool"):
        PolicyValueNet(action_dim=2, global_cond_dim=40, n_formula_features=12, pool="flatten")


def test_targets_are_the_formula_values_of_the_windows_agent_positions():
    windows = PolicyWindows(load_demos(), 16, 2, 8)
    index = np.arange(0, len(windows), 97)
    formulas = [parse("G !p0"), parse("F p0")]
    targets = pusht_value.window_targets(windows, formulas, index)
    inside = pusht.label(torch.as_tensor(windows.agent_xy(index))).numpy() > 0
    for k, f in enumerate(formulas):
        np.testing.assert_array_equal(targets[:, k] > 0, check(f, inside, list(pusht_value.PROPS)))
    assert 0 < (targets[:, 0] > 0).mean() < 1  # some windows visit p0 (it sits on the goal), some do not


def test_action_targets_read_the_planned_targets_and_leave_the_authors_key_alone():
    windows = PolicyWindows(load_demos(), 16, 2, 8)
    index = np.arange(0, len(windows), 97)
    formulas = [parse("G !p0")]
    targets = pusht_value.window_targets(windows, formulas, index, of="actions")
    planned = pusht.label(torch.as_tensor(windows.action_xy(index))).numpy() > 0
    np.testing.assert_array_equal(targets[:, 0] > 0, check(formulas[0], planned, list(pusht_value.PROPS)))
    assert not np.array_equal(windows.action_xy(index), windows.agent_xy(index))  # the targets lead the agent
    smoke = get_profile("smoke")
    states = pusht_value.pusht_value_spec(smoke, "h16", formulas)
    actions = pusht_value.pusht_value_spec(smoke, "h16", formulas, targets_of="actions")
    assert "targets_of" not in str(pusht_value.pusht_value_folder(states)[1])  # the authors' key as before
    assert pusht_value.pusht_value_folder(actions)[0] != pusht_value.pusht_value_folder(states)[0]
    with pytest.raises(ValueError, match="targets_of"):
        pusht_value.pusht_value_spec(smoke, "h16", formulas, targets_of="plans")


def test_a_value_model_trains_once_and_guides_the_policy(tmp_path, monkeypatch):
    from ltldog.experiments.pusht_policy import ensure_policy

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))  # the value model and the smoke policy
    smoke = get_profile("smoke")
    formulas = avoidance_formulas()
    spec = pusht_value.pusht_value_spec(smoke, "h16", formulas)
    model = pusht_value.ensure_pusht_value(spec, progress=False)
    saved = torch.load(pusht_value.pusht_value_folder(spec)[0] / "model.pt", weights_only=True)
    assert len(saved["losses"]) == 20 and saved["held_out_losses"]
    monkeypatch.setattr(pusht_value, "_train", lambda *a, **k: pytest.fail("trained twice"))
    pusht_value.ensure_pusht_value(spec, progress=False)
    policy = ensure_policy(smoke, "h16", progress=False)
    settings = LearnedGuidanceConfig(scale=1.0, n_guide_steps=2, t_stopgrad=0)
    with torch.no_grad():
        model.net.head[-1].bias.fill_(-10.0)  # every prediction negative: the guide must act
    guide = pusht_value.regressor_guide(model, [formulas[0], formulas[5]], settings)
    history = pusht.lowdim_obs(np.stack([pusht.initial_state(s, "ltl") for s in (100000, 100001)])[:, None].repeat(2, 1))
    plain = policy.act(history, None, generator=torch.Generator().manual_seed(0))
    guided = policy.act(history, guide, generator=torch.Generator().manual_seed(0))
    assert guided.shape == plain.shape and np.isfinite(guided).all() and not np.allclose(guided, plain)
    through = pusht_value.posterior_regressor_guide(model, [formulas[0], formulas[5]], settings)  # ltldog_r_posterior
    moved = policy.act(history, through, generator=torch.Generator().manual_seed(0))
    assert np.isfinite(moved).all() and not np.allclose(moved, plain)


def test_a_longer_value_model_goes_on_from_a_shorter_ones_checkpoint(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    smoke = get_profile("smoke")
    formulas = avoidance_formulas()[:2]
    short = pusht_value.pusht_value_spec(smoke, "h16", formulas)
    longer = pusht_value.pusht_value_spec(smoke.override(policy_value_train={"steps": short.train.steps + 10}),
                                          "h16", formulas)
    pusht_value.ensure_pusht_value(short, progress=False)
    extended, real_train = [], pusht_value.train
    monkeypatch.setattr(pusht_value, "train", lambda *a, **k: extended.append(k["extend"]) or real_train(*a, **k))
    pusht_value.ensure_pusht_value(longer, progress=False)
    assert extended == [pusht_value.pusht_value_folder(short)[0] / "train.pt"]
    first, second = (torch.load(pusht_value.pusht_value_folder(s)[0] / "model.pt", weights_only=True)
                     for s in (short, longer))
    assert len(second["losses"]) == short.train.steps + 10 and second["losses"][:short.train.steps] == first["losses"]


def test_the_posterior_variant_reads_the_actions_model_through_the_denoiser():
    from ltldog.experiments import pusht_ltl

    smoke, formulas = get_profile("smoke"), avoidance_formulas()
    through = pusht_ltl.pusht_guidance("ltldog_r_posterior", smoke, "h16", formulas)
    actions = pusht_ltl.pusht_guidance("ltldog_r_actions", smoke, "h16", formulas)
    assert through.through_denoiser and not actions.through_denoiser
    assert through.value == actions.value  # one trained model: the targets over the planned actions
    plain = pusht_ltl.pusht_guidance("ltldog_r", smoke, "h16", formulas)
    assert "through_denoiser" not in str(as_data(plain))  # the earlier methods keep their keys
    assert "through_denoiser" in str(as_data(through))


def test_the_margin_variant_is_ltldog_r_guiding_to_a_margin():
    from ltldog.experiments import pusht_ltl

    smoke, (formulas, _) = get_profile("smoke"), pusht_ltl.temporal_formulas()
    margin = pusht_ltl.pusht_guidance("ltldog_r_margin", smoke, "h192", formulas)
    plain = pusht_ltl.pusht_guidance("ltldog_r", smoke, "h192", formulas)
    assert margin.value == plain.value  # the same value model (targets over the executed positions)
    assert margin.guide.margin > 0 and plain.guide.margin == 0
    assert margin.guide == dataclasses.replace(plain.guide, margin=margin.guide.margin)
    assert pusht_ltl.pusht_guidance("ltldog_r_margin_replan", smoke, "h192", formulas).guidance == margin
    with pytest.raises(ValueError, match="no settings for PushT task 'h16'"):
        pusht_ltl.pusht_guidance("ltldog_r_margin", smoke, "h16", avoidance_formulas())


def test_selection_executes_the_candidate_its_score_rates_highest(tmp_path, monkeypatch):
    from ltldog.experiments.pusht_policy import PlanSelection, ensure_policy

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    policy = ensure_policy(get_profile("smoke"), "h16", progress=False)
    history = pusht.lowdim_obs(np.stack([pusht.initial_state(s, "ltl") for s in (100000, 100001)])[:, None].repeat(2, 1))
    seen = {}

    def leftmost(histories, plans):  # rate a plan by how far left its targets lie
        seen["histories"] = histories
        return -plans[..., 0].mean(axis=1)

    candidates = policy.act(np.repeat(history, 3, axis=0), None, generator=torch.Generator().manual_seed(0))
    chosen = PlanSelection(3, leftmost).act(policy, history, None, torch.Generator().manual_seed(0))
    best = candidates.reshape(2, 3, *candidates.shape[1:])[:, :, :, 0].mean(axis=2).argmin(axis=1)
    assert np.array_equal(chosen, candidates.reshape(2, 3, *candidates.shape[1:])[[0, 1], best])
    assert np.array_equal(seen["histories"], np.repeat(history, 3, axis=0))  # rows of an episode adjacent
    with pytest.raises(ValueError, match="candidates"):
        PlanSelection(0, leftmost)
    from ltldog.experiments import pusht_ltl  # the method end to end: its value model trained, an episode run

    formulas = avoidance_formulas()
    guidance = pusht_ltl.pusht_guidance("ltldog_r_actions_select", get_profile("smoke"), "h16", formulas)
    trials = pusht_ltl.episode_trials(policy, formulas[:1], [100000], guidance=guidance)
    assert len(trials["score"]) == 1 and trials["sat_exact"].dtype == bool


def test_the_value_score_rates_plans_as_the_model_reads_them_at_t0():
    from ltldog.experiments.pusht_ltl import SELECT_CANDIDATES, PushTSelected, pusht_guidance
    from ltldog.data.windows import Normalizer
    from ltldog.experiments.pusht_policy import H16, DiffusionPolicy
    from ltldog.models.diffusion import GaussianDiffusion

    smoke, formulas = get_profile("smoke"), avoidance_formulas()
    selected = pusht_guidance("ltldog_r_actions_select", smoke, "h16", formulas)
    assert isinstance(selected, PushTSelected) and selected.candidates == SELECT_CANDIDATES
    assert selected.guidance == pusht_guidance("ltldog_r_actions", smoke, "h16", formulas)
    torch.manual_seed(0)
    net = PolicyValueNet(action_dim=2, global_cond_dim=40, n_formula_features=len(pusht_value.vocabulary(
        list(pusht_value.PROPS))), down_dims=(8, 16), step_embed_dim=8, hidden=16)
    model = pusht_value.PushTValueModel(net, 20)
    normalizer = Normalizer.fit(np.random.default_rng(0).uniform(0, 512, (50, 22)),
                                {"observation": slice(0, 20), "action": slice(20, 22)})
    histories = np.random.default_rng(2).uniform(0, 512, (4, 2, 20))
    plans = np.random.default_rng(3).uniform(0, 512, (4, 16, 2))
    rows = [formulas[0], formulas[0], formulas[5], formulas[5]]
    policy = DiffusionPolicy(GaussianDiffusion(net, knots=16, observation_dim=0, action_dim=2, n_diffusion_steps=20,
                                               prediction="epsilon"), normalizer, H16)  # only its normaliser is read
    got = pusht_value.value_score(model, policy, rows)(histories, plans)
    x = torch.tensor(normalizer["action"].normalize(plans), dtype=torch.float32)
    obs = torch.tensor(normalizer["observation"].normalize(histories), dtype=torch.float32).reshape(4, -1)
    with torch.no_grad():
        want = net(x, torch.zeros(4, dtype=torch.long), obs, net.formula(model.graphs(rows)))
    assert got.shape == (4,) and np.allclose(got, want.numpy(), atol=1e-6)


def test_the_guided_data_variant_trains_on_ltldog_s_rollouts_of_its_own_starts(tmp_path, monkeypatch):
    from ltldog.experiments import pusht_ltl
    from ltldog.experiments.configs import for_maze
    from ltldog.experiments.pusht_policy import TASKS, DiffusionPolicy, build_policy_diffusion, policy_folder

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    smoke, formulas = get_profile("smoke"), pusht_ltl.temporal_formulas()[0][:2]
    config, task = for_maze(smoke.policy, "h192"), TASKS["h192"]  # an untrained policy of the smoke one's identity
    normalizer = PolicyWindows(load_demos(config.demos), task.horizon, task.n_obs_steps, task.n_action_steps).normalizer
    policy = DiffusionPolicy(build_policy_diffusion(config, task), normalizer, task, config.sampling_steps,
                             identity=policy_folder(smoke, "h192")[1])
    guided = pusht_ltl.pusht_guidance("ltldog_r_guided_data", smoke, "h192", formulas)
    plain = pusht_ltl.pusht_guidance("ltldog_r", smoke, "h192", formulas)
    assert guided.guide == plain.guide and guided.rollouts.guidance == pusht_ltl.POSTERIOR["ltldog_s", "h192"]
    assert guided.value == dataclasses.replace(plain.value, rollouts=guided.value.rollouts) and guided.value.rollouts
    assert "rollouts" not in str(as_data(plain))  # LTLDoG-R keeps its keys
    test_starts = set(smoke.evaluation.pusht_seeds())
    assert not test_starts & set(guided.rollouts.seeds())
    with pytest.raises(ValueError, match="trains on rollouts"):
        pusht_value.ensure_pusht_value(guided.value, progress=False)
    data = pusht_ltl.guided_rollouts(policy, guided.rollouts, formulas)
    n = len(formulas) * guided.rollouts.n_starts
    assert data["key"] == guided.value.rollouts and len(data["episode_ends"]) == n == len(data["formula"])
    assert data["state"].shape == (data["episode_ends"][-1], 5) and data["action"].shape == (len(data["state"]), 2)
    windows = PolicyWindows(data, 192, 2, 191)
    assert len(windows) == n * 191  # every 191-action episode gives as many windows as a demonstration of its length
    monkeypatch.setattr(pusht_ltl, "episode_trials", lambda *a, **k: pytest.fail("stepped twice"))
    model = pusht_ltl.value_model(policy, guided)
    saved = torch.load(pusht_value.pusht_value_folder(guided.value)[0] / "model.pt", weights_only=True)
    assert len(saved["losses"]) == 20 and isinstance(model, pusht_value.PushTValueModel)
    with pytest.raises(ValueError, match="no settings for PushT task 'h16'"):
        pusht_ltl.pusht_guidance("ltldog_r_guided_data", smoke, "h16", avoidance_formulas())
