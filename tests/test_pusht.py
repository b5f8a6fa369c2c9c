"""PushT world, expert, demonstrations and augmentation."""
import os

import numpy as np
import pytest
import torch

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

from ltldog.data import pusht as demos  # noqa: E402
from ltldog.data.pusht_build import augment_demos  # noqa: E402
from ltldog.data.pusht_augment import SYMMETRIES, map_episode, map_points, map_states  # noqa: E402
from ltldog.data.pusht_expert import Expert, solve  # noqa: E402
from ltldog.envs import pusht  # noqa: E402
from ltldog.envs.pusht_batch import BatchWorld  # noqa: E402


@pytest.fixture
def env():
    e = pusht.make(seed=0)
    yield e
    e.close()


def test_set_state_is_exact_where_gym_pushts_order_is_not(env):
    pusht.set_state(env, np.array([100.0, 100.0, *pusht.GOAL_POSE]))
    assert env.unwrapped._get_coverage() == pytest.approx(1.0)
    env.reset(options={"reset_to_state": [100.0, 100.0, *pusht.GOAL_POSE]})  # position, then angle
    assert env.unwrapped._get_coverage() < 0.5


def test_snapshot_restore_round_trip(env):
    pusht.set_state(env, np.array([60.0, 60.0, 300.0, 300.0, 1.0]))
    env.step(np.array([80.0, 70.0]))
    snap = pusht.snapshot(env)
    first = [env.step(np.array([90.0, 100.0]))[0] for _ in range(5)]  # no contact: exact
    pusht.restore(env, snap)
    np.testing.assert_array_equal(pusht.snapshot(env), snap)
    again = [env.step(np.array([90.0, 100.0]))[0] for _ in range(5)]
    np.testing.assert_array_equal(first, again)


def test_geometry_matches_the_env(env):
    for seed in range(5):
        state = pusht.initial_state(seed, "dp")
        pusht.set_state(env, state)
        vertices = env.unwrapped.get_keypoints(env.unwrapped._block_shapes)
        mine = pusht.to_world(state[2:5], pusht.T_VERTICES)
        assert np.linalg.norm(vertices[:, None] - mine[None], axis=-1).min(1).max() < 1e-9
        assert pusht.coverage(state[2:5]) == pytest.approx(env.unwrapped._get_coverage())
    assert pusht.vertex_error(pusht.GOAL_POSE) == pytest.approx(0.0, abs=1e-9)
    assert pusht.distance_to_t(pusht.GOAL_POSE, pusht.GOAL_POSE[:2]) == 0.0  # the origin lies in the bar
    assert pusht.distance_to_t(np.zeros(3), np.array([0.0, -10.0])) == pytest.approx(10.0)


def test_region_signs_and_gradient():
    xy = torch.tensor([[260.0, 255.0], [305.0, 225.0], [0.0, 0.0]], requires_grad=True)
    lab = pusht.label(xy)
    assert lab.shape == (3, 4)
    value = lab.detach()
    assert value[0, 0] == pytest.approx(1.0) and value[1, 1] == pytest.approx(0.0, abs=1e-6)
    assert (value[2] < 0).all() and (value[0, 1:] < 0).all()
    lab[0, 2].backward()
    assert xy.grad[0].abs().sum() > 0
    assert float(pusht.label(np.array([160.0, 320.0]))[3]) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="positions"):
        pusht.label(torch.zeros(3))


def test_ltl_starts_avoid_regions_and_dp_matches_randomstate():
    for seed in range(100000, 100020):
        s = pusht.initial_state(seed, "ltl")
        assert (pusht.label(s[:2]) <= 0).all() and (pusht.label(s[2:4]) <= 0).all()
    rs = np.random.RandomState(7)
    expected = [rs.randint(50, 450), rs.randint(50, 450), rs.randint(100, 400), rs.randint(100, 400),
                rs.randn() * 2 * np.pi - np.pi]
    np.testing.assert_allclose(pusht.initial_state(7, "dp"), expected)
    with pytest.raises(ValueError, match="variant"):
        pusht.initial_state(0, "nope")


def test_batch_world_reproduces_the_env(env):
    pusht.set_state(env, np.array([200.0, 150.0, 230.0, 250.0, 0.5]))
    world = BatchWorld(4)
    world.load(pusht.snapshot(env))
    for action in np.random.default_rng(0).uniform(150, 350, size=(15, 2)):  # pushes the T
        obs = env.step(action)[0]
        world.step(np.repeat(action[None], 4, 0))
    np.testing.assert_allclose(world.block_poses()[:, :2], np.repeat(obs[None, 2:4], 4, 0), atol=1e-6)
    np.testing.assert_allclose(world.agent_xy, np.repeat(obs[None, :2], 4, 0), atol=1e-6)


def test_expert_solves_an_easy_start_within_the_speed_limit():
    start = np.array([256.0, 420.0, 256.0, 270.0, np.pi / 4])  # the T 14 px off its goal
    episode = solve(0, max_steps=120, start=start)
    assert episode["success"] and episode["rewards"][-1] == 1.0
    lead = np.linalg.norm(episode["actions"] - episode["states"][:, :2], axis=1)
    assert lead.max() <= 40.0 + 1e-6


def test_expert_is_deterministic_per_seed():
    a, b = Expert(seed=3), Expert(seed=3)
    snap = np.array([100.0, 100.0, 0, 0, 300.0, 300.0, 1.0, 0, 0, 0])
    np.testing.assert_array_equal(a.act(snap, 100), b.act(snap, 100))


def _episode(seed=0, n=12):
    rng = np.random.default_rng(seed)
    states = np.column_stack([rng.uniform(50, 450, (n, 4)), rng.uniform(0, 2 * np.pi, n)])
    return {"states": states, "actions": rng.uniform(0, 512, (n, 2)), "final_state": states[-1],
            "n_contacts": np.zeros(n)}


@pytest.mark.parametrize("path", ["demos.zarr.zip", "demos.zarr"])
def test_demos_round_trip(tmp_path, path):
    eps = [_episode(0), _episode(1, 7)]
    out = demos.write_demos(eps, tmp_path / path)
    loaded = demos.load_demos(out)
    np.testing.assert_array_equal(loaded["episode_ends"], [12, 19])
    np.testing.assert_allclose(loaded["state"][12:], eps[1]["states"], rtol=1e-6)
    assert loaded["keypoint"].shape == (19, 9, 2) and loaded["action"].shape == (19, 2)
    split = demos.episodes(loaded)
    assert [len(e["state"]) for e in split] == [12, 7]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


def test_compact_demos_store_states_and_actions_and_load_the_same(tmp_path):
    import zarr

    eps = [_episode(0), _episode(1, 7)]
    full = demos.load_demos(demos.write_demos(eps, tmp_path / "full.zarr.zip"))
    out = demos.write_demos(eps, tmp_path / "compact.zarr", compact=True)
    assert sorted(zarr.open_group(str(out), mode="r")["data"].array_keys()) == ["action", "state"]
    compact = demos.load_demos(out)
    for key in ("state", "action", "keypoint", "episode_ends"):
        np.testing.assert_array_equal(compact[key], full[key])
    assert demos.demo_path("augmented") == demos.AUGMENTED_DEMOS and demos.demo_path(None) == demos.DEFAULT_DEMOS
    assert demos.demo_path(out) == out


def test_loader_reads_the_authors_layout(tmp_path):
    import zarr

    root = zarr.open_group(str(tmp_path / "authors.zarr"), mode="w", zarr_format=2)
    root.create_array("data/state", data=np.ones((10, 5), np.float32))
    root.create_array("data/action", data=np.ones((10, 2), np.float32))
    root.create_array("data/keypoint", data=np.ones((10, 9, 2), np.float32))
    root.create_array("data/img", data=np.zeros((10, 4, 4, 3), np.uint8))
    root.create_array("meta/episode_ends", data=np.array([4, 10]))
    loaded = demos.load_demos(tmp_path / "authors.zarr")
    assert loaded["img"].shape == (10, 4, 4, 3) and list(loaded["episode_ends"]) == [4, 10]
    zarr.open_group(str(tmp_path / "bad.zarr"), mode="w", zarr_format=2).create_array(
        "data/state", data=np.ones((3, 5)))
    with pytest.raises(ValueError, match="missing data/action"):
        demos.load_demos(tmp_path / "bad.zarr")
    with pytest.raises(FileNotFoundError):
        demos.load_demos(tmp_path / "none.zarr")


def test_symmetries_form_the_square_group():
    xy = np.array([[10.0, 20.0], [300.0, 100.0]])
    np.testing.assert_allclose(map_points(map_points(xy, 2, False), 2, False), xy)
    np.testing.assert_allclose(map_points(map_points(xy, 0, True), 0, True), xy)
    images = {tuple(map_points(xy, k, m).round(6).ravel()) for k, m in SYMMETRIES}
    assert len(images) == 8
    assert ((map_points(xy, 1, True) >= 0) & (map_points(xy, 1, True) <= 512)).all()


def test_augmentation_maps_trajectory_and_reward_consistently():
    episode = _episode(3)
    for k, mirror in SYMMETRIES:
        mapped = map_episode(episode, k, mirror)
        goal = map_states(np.array([0.0, 0.0, *pusht.GOAL_POSE]), k, mirror)[2:5]
        # the T's vertex error to the mapped goal is the original's to the true goal
        moved = pusht.to_world(pusht.block_pose(mapped["states"]), pusht.T_VERTICES)
        err = np.linalg.norm(moved - pusht.to_world(goal, pusht.T_VERTICES)[None], axis=-1).mean(-1)
        np.testing.assert_allclose(err, pusht.vertex_error(pusht.block_pose(episode["states"])),
                                   atol=1e-6)
        cover = pusht.coverage(pusht.block_pose(np.concatenate([mapped["states"][1:], mapped["final_state"][None]])))
        np.testing.assert_allclose(mapped["rewards"], np.clip(cover / 0.95, 0, 1))
    identity = map_episode({**episode, "states": np.array([[0, 0, *pusht.GOAL_POSE]] * 2),
                            "final_state": np.array([0, 0, *pusht.GOAL_POSE]), "actions": np.zeros((2, 2))}, 1, True)
    assert identity["rewards"].min() == pytest.approx(1.0)  # mirror + quarter turn fixes the goal


def test_augment_demos_adds_expert_continued_copies(tmp_path):
    start = np.array([256.0, 420.0, 256.0, 270.0, np.pi / 4])
    base = solve(0, max_steps=120, start=start)
    source = demos.write_demos([base], tmp_path / "base.zarr.zip")
    out = augment_demos(source, 2, tmp_path / "aug.zarr.zip", seed=1, workers=1, cache=tmp_path / "cache")
    loaded = demos.load_demos(out)
    assert len(loaded["episode_ends"]) == 2
    last = demos.episodes(loaded)[1]["state"][-1].astype(np.float64)
    assert pusht.vertex_error(last[2:5]) < 10.0  # the copy was carried back to the true goal
    assert len(list((tmp_path / "cache").glob("*.npz"))) >= 1  # cached for resuming
    assert "keypoint" in loaded and "n_contacts" not in loaded  # compact: recomputed keypoints
    trimmed = demos.episodes(demos.load_demos(augment_demos(source, 2, tmp_path / "trim.zarr.zip", seed=1, workers=1,
                                                           cache=tmp_path / "cache", trim=True)))[1]
    whole = demos.episodes(loaded)[1]
    np.testing.assert_array_equal(trimmed["state"], whole["state"][len(base["states"]) - 1:])  # the expert's part only


def test_lowdim_obs_is_keypoints_then_agent():
    states = np.array([[10.0, 20.0, *pusht.GOAL_POSE], [30.0, 40.0, 200.0, 210.0, 0.3]])
    obs = pusht.lowdim_obs(states)
    assert obs.shape == (2, 20)
    np.testing.assert_allclose(obs[:, 18:], states[:, :2])
    np.testing.assert_allclose(obs[1, :18].reshape(9, 2), pusht.to_world(states[1, 2:5], pusht.KEYPOINTS_LOCAL))
    # keypoints ride with the block: inside the T at any pose
    assert (pusht.distance_to_t(states[1, None, 2:5], obs[1, :18].reshape(9, 2)) < 1.0).all()


def test_t_outline_bounds_the_union_of_the_two_rectangles():
    import shapely

    outline = shapely.Polygon(pusht.T_OUTLINE)
    union = shapely.union_all([shapely.box(*r) for r in pusht.T_RECTS])
    assert outline.is_valid and outline.exterior.is_ccw
    assert outline.symmetric_difference(union).area == 0.0
