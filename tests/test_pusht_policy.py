"""Diffusion Policy on PushT: training windows as diffusion_policy cuts them, the runner's
determinism, and the score against a hand-computed coverage."""
import numpy as np
import pytest
import torch

from ltldog.data.pusht import load_demos
from ltldog.data.pusht_windows import PUSHT_FIELDS, PolicyWindows
from ltldog.envs import pusht
from ltldog.experiments.pusht_policy import DiffusionPolicy, PushTTask, reward, run_episodes
from ltldog.models.conditional_unet import ConditionalUnet1D
from ltldog.models.diffusion import GaussianDiffusion


@pytest.fixture(scope="module")
def demos():
    return load_demos()


def test_windows_pad_at_episode_edges_and_never_span_two_episodes(demos):
    w = PolicyWindows(demos, horizon=16, n_obs_steps=2, n_action_steps=8)
    ends = demos["episode_ends"]
    lengths = np.diff(np.concatenate([[0], ends]))
    assert len(w) == int(np.sum(lengths - 16 + 1 + 7 + 1))  # pad 1 before, 7 after
    actions, condition = w.batch(np.arange(len(w)))
    assert actions.shape == (len(w), 16, 2) and condition.shape == (len(w), 40)
    first = w.batch(np.array([0]))  # starts one step before episode 0: its first step repeated
    raw = w.normalizer.normalize(w.data[:16]).astype(np.float32)
    torch.testing.assert_close(first[0][0, 0], torch.from_numpy(raw[0, PUSHT_FIELDS["action"]]))
    torch.testing.assert_close(first[0][0, 1:], torch.from_numpy(raw[:15, PUSHT_FIELDS["action"]]))
    obs = raw[:, PUSHT_FIELDS["observation"]]
    torch.testing.assert_close(first[1][0], torch.from_numpy(np.concatenate([obs[0], obs[0]])))
    last = w.batch(np.array([len(w) - 1]))[0][0]  # ends 7 steps past the last episode's end
    torch.testing.assert_close(last[-8:], last[-1:].expand(8, 2))
    train, held = w.split()
    assert w.episode_of[train].max() < w.episode_of[held].min()


def test_first_starts_keeps_each_episodes_first_windows_and_the_normaliser(demos):
    every = PolicyWindows(demos, horizon=16, n_obs_steps=2, n_action_steps=8)
    first = PolicyWindows(demos, horizon=16, n_obs_steps=2, n_action_steps=8, first_starts=3)
    begins = np.concatenate([[0], demos["episode_ends"][:-1]])
    assert len(first) == 3 * len(begins)  # every base episode is longer than 3 windows
    assert np.array_equal(first.rows[:, 2] - first.rows[:, 0], np.tile([-1, 0, 1], len(begins)))
    assert {tuple(r) for r in first.rows} <= {tuple(r) for r in every.rows}
    np.testing.assert_array_equal(first.normalizer.state_dict()["low"], every.normalizer.state_dict()["low"])
    with pytest.raises(ValueError, match="first_starts"):
        PolicyWindows(demos, horizon=16, n_obs_steps=2, n_action_steps=8, first_starts=0)


def tiny_policy(task: PushTTask, demos) -> DiffusionPolicy:
    torch.manual_seed(0)
    net = ConditionalUnet1D(action_dim=2, global_cond_dim=task.n_obs_steps * 20, down_dims=(8, 16, 32),
                            step_embed_dim=8)
    diffusion = GaussianDiffusion(net, knots=task.horizon, observation_dim=0, action_dim=2,
                                  n_diffusion_steps=5, prediction="epsilon")
    normalizer = PolicyWindows(demos, task.horizon, task.n_obs_steps, task.n_action_steps).normalizer
    return DiffusionPolicy(diffusion, normalizer, task)


def test_the_runner_is_deterministic_for_a_seed_and_replans_closed_loop(demos):
    task = PushTTask(horizon=16, n_obs_steps=2, n_action_steps=8, closed_loop=True, max_steps=20)
    policy = tiny_policy(task, demos)
    a = run_episodes(policy, [100000, 100001, 100002], seed=3)
    b = run_episodes(policy, [100000, 100001, 100002], seed=3)
    c = run_episodes(policy, [100000, 100001, 100002], seed=4)
    assert a["states"].shape == (3, 21, 5) and a["actions"].shape == (3, 20, 2)
    np.testing.assert_array_equal(a["states"], b["states"])
    assert not np.array_equal(a["states"], c["states"])
    starts = np.stack([pusht.initial_state(s, "ltl") for s in (100000, 100001, 100002)])
    np.testing.assert_allclose(a["states"][:, 0], starts)
    np.testing.assert_allclose(a["score"], reward(a["states"]).max(1))
    assert ((0 <= a["score"]) & (a["score"] <= 1)).all()


def test_open_loop_executes_one_plan(demos):
    task = PushTTask(horizon=32, n_obs_steps=2, n_action_steps=31, closed_loop=False, max_steps=31)
    out = run_episodes(tiny_policy(task, demos), [100000], seed=0)
    assert task.executed == 31 and out["actions"].shape == (1, 31, 2)


def test_the_reward_against_a_hand_computed_coverage():
    """The goal T moved 15 px along its bar: the bar keeps (120 - 15) x 30 px, the stem
    (30 - 15) x 90 px of the goal's 6,300 px, so coverage 4500 / 6300 and reward that / 0.95."""
    shift = pusht.to_world(pusht.GOAL_POSE, np.array([[15.0, 0.0]]))[0] - pusht.GOAL_POSE[:2]
    at_goal = np.r_[0.0, 0.0, pusht.GOAL_POSE]
    moved = np.r_[0.0, 0.0, pusht.GOAL_POSE[:2] + shift, pusht.GOAL_POSE[2]]
    assert reward(at_goal) == pytest.approx(1.0)
    assert reward(moved) == pytest.approx(4500 / 6300 / 0.95, rel=1e-6)


def test_ensure_policy_trains_once_then_loads(tmp_path, monkeypatch):
    from ltldog.experiments import pusht_policy
    from ltldog.experiments.profiles import get_profile

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    smoke = get_profile("smoke")
    policy = pusht_policy.ensure_policy(smoke, "h16", progress=False)
    folder, identity = pusht_policy.policy_folder(smoke, "h16")
    saved = torch.load(folder / "model.pt", weights_only=True)
    assert saved["config"] == identity and len(saved["losses"]) == 20 and saved["held_out_losses"]
    assert policy.training["losses"] == saved["losses"] and policy.training["held_out_losses"] == saved["held_out_losses"]
    monkeypatch.setattr(pusht_policy, "train", lambda *a, **k: pytest.fail("trained twice"))
    again = pusht_policy.ensure_policy(smoke, "h16", progress=False)
    for a, b in zip(policy.diffusion.parameters(), again.diffusion.parameters()):
        torch.testing.assert_close(a, b)
    with pytest.raises(ValueError, match="unknown PushT task"):
        pusht_policy.policy_folder(smoke, "h32")


def test_a_longer_policy_goes_on_from_a_shorter_ones_checkpoint(tmp_path, monkeypatch):
    from ltldog.experiments import pusht_policy
    from ltldog.experiments.profiles import get_profile

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    smoke = get_profile("smoke")
    longer = smoke.override(policy_train={"steps": {"h16": 30, "h192": 20}})
    pusht_policy.ensure_policy(smoke, "h16", progress=False)
    extended, real_train = [], pusht_policy.train
    monkeypatch.setattr(pusht_policy, "train", lambda *a, **k: extended.append(k["extend"]) or real_train(*a, **k))
    pusht_policy.ensure_policy(longer, "h16", progress=False)
    assert extended == [pusht_policy.policy_folder(smoke, "h16")[0] / "train.pt"]
    short = torch.load(pusht_policy.policy_folder(smoke, "h16")[0] / "model.pt", weights_only=True)
    long = torch.load(pusht_policy.policy_folder(longer, "h16")[0] / "model.pt", weights_only=True)
    assert len(long["losses"]) == 30 and long["losses"][:20] == short["losses"]


def test_rollouts_are_cached_by_policy_starts_and_seed(tmp_path, monkeypatch):
    from ltldog.experiments import pusht_policy
    from ltldog.experiments.profiles import get_profile

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    policy = pusht_policy.ensure_policy(get_profile("smoke"), "h192", progress=False)
    first = pusht_policy.cached_episodes(policy, [100000, 100001], seed=1)
    np.testing.assert_array_equal(first["states"], pusht_policy.run_episodes(policy, [100000, 100001], seed=1)["states"])
    def stepped(*args, **kwargs):
        raise RuntimeError("stepped twice")

    monkeypatch.setattr(pusht_policy, "run_episodes", stepped)
    again = pusht_policy.cached_episodes(policy, [100000, 100001], seed=1)
    assert all(np.array_equal(first[k], again[k]) for k in pusht_policy.EPISODE_KEYS)
    assert len(list((tmp_path / "rollouts").glob("pusht-*.npz"))) == 1
    with pytest.raises(RuntimeError, match="stepped twice"):  # another seed is another run
        pusht_policy.cached_episodes(policy, [100000, 100001], seed=2)
    with pytest.raises(ValueError, match="no cache identity"):
        pusht_policy.cached_episodes(tiny_policy(H192_SHORT, load_demos()), [100000])


H192_SHORT = PushTTask(horizon=32, n_obs_steps=2, n_action_steps=31, closed_loop=False, max_steps=31)
