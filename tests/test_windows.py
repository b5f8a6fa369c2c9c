import numpy as np
import pytest

from ltldog.data.maze2d import generate
from ltldog.data.windows import Normalizer, WindowDataset, goal_region_paths
from ltldog.envs import maze2d


@pytest.fixture(scope="module")
def data():
    maze = maze2d.make("umaze")
    return maze, generate(maze, 6000, seed=2, progress=False)


def test_normalizer_round_trip_and_range():
    x = np.random.default_rng(0).normal(size=(500, 6)) * [1, 2, 3, 4, 5, 6]
    norm = Normalizer.fit(x)
    y = norm.normalize(x)
    assert y.min() == pytest.approx(-1) and y.max() == pytest.approx(1)
    np.testing.assert_allclose(norm.unnormalize(y), x)
    again = Normalizer.from_state_dict(norm.state_dict())
    np.testing.assert_allclose(again.normalize(x), y)
    assert norm.unnormalize(np.full(6, 5.0)) == pytest.approx(norm.high)  # clipped first


def test_paths_end_where_the_agent_leaves_the_goal_region(data):
    maze, stream = data
    paths = goal_region_paths(stream, maze)
    assert sum(p.stop - p.start for p in paths) == len(stream) and len(paths) > 3
    d = np.linalg.norm(stream.observations[:, :2] - maze.goal_xy, axis=1)
    for p in paths[:-1]:
        assert d[p.stop - 1] <= 0.5 < d[p.stop]


@pytest.mark.parametrize("stride", [1, 3])
def test_windows_stay_inside_one_path(data, stride):
    maze, stream = data
    ds = WindowDataset(stream, maze, knots=32, stride=stride)
    item = ds[len(ds) // 2]
    assert item["trajectory"].shape == (32, 6)
    assert np.abs(item["trajectory"]).max() <= 1.0 + 1e-6
    np.testing.assert_array_equal(item["cond"][0], item["trajectory"][0, 2:])
    np.testing.assert_array_equal(item["cond"][31], item["trajectory"][-1, 2:])
    span = 31 * stride + 1
    bounds = [(p.start, p.stop) for p in goal_region_paths(stream, maze)]
    for s in ds.starts[:: max(1, len(ds) // 50)]:
        assert any(a <= s and s + span <= b for a, b in bounds)
    # consecutive window steps are `stride` stream steps apart
    raw = ds.normalizer.unnormalize(item["trajectory"])
    s = ds.starts[len(ds) // 2]
    np.testing.assert_allclose(raw[1, 2:], stream.observations[s + stride], atol=1e-5)


def test_the_held_out_windows_lie_in_other_paths(data):
    maze, stream = data
    ds = WindowDataset(stream, maze, knots=16, stride=2)
    train, held = ds.split(0.2)
    assert len(train) and len(held) and len(train) + len(held) == len(ds)
    assert ds.path_of[train].max() < ds.path_of[held].min()  # whole paths: no step is shared
    share = (ds.path_of[-1] + 1 - ds.path_of[held].min()) / (ds.path_of[-1] + 1)
    assert share == pytest.approx(0.2, abs=0.1)
    with pytest.raises(ValueError, match="held_out"):
        ds.split(1.0)


def test_too_short_stream_is_a_clear_error(data):
    maze, stream = data
    with pytest.raises(ValueError, match="generate a longer stream"):
        WindowDataset(stream, maze, knots=100_000)


def test_any_goal_knot_pins_one_random_interior_knot_per_batch(data):
    from ltldog.experiments.train import window_batches

    maze, stream = data
    dataset = WindowDataset(stream, maze, knots=8, stride=4)
    index = dataset.split()[0]
    last = window_batches(dataset, index)(np.random.default_rng(0), 5)[1]
    assert sorted(last) == [0, 7]
    seen = set()
    for k in range(30):
        x0, cond = window_batches(dataset, index, "any")(np.random.default_rng(k), 5)
        (goal,) = set(cond) - {0}
        seen.add(goal)
        np.testing.assert_array_equal(cond[goal].numpy(), x0[:, goal, 2:].numpy())
    assert seen <= set(range(1, 8)) and len(seen) >= 5


def test_an_option_at_its_default_leaves_the_cache_key_alone():
    from ltldog.experiments.configs import PlannerConfig, as_data, config_hash

    assert "goal_knots" not in as_data(PlannerConfig())
    assert as_data(PlannerConfig(goal_knots="any"))["goal_knots"] == "any"
    assert config_hash(PlannerConfig(goal_knots="any")) != config_hash(PlannerConfig())
    with pytest.raises(ValueError, match="goal_knots"):
        PlannerConfig(goal_knots="middle")


def test_lengths_cut_each_batch_to_a_random_multiple_with_the_goal_last(data):
    from ltldog.experiments.train import window_batches

    maze, stream = data
    dataset = WindowDataset(stream, maze, knots=16, stride=4)
    seen = set()
    for k in range(30):
        x0, cond = window_batches(dataset, dataset.split()[0], "lengths", 4)(np.random.default_rng(k), 5)
        assert sorted(cond) == [0, x0.shape[1] - 1]
        np.testing.assert_array_equal(cond[x0.shape[1] - 1].numpy(), x0[:, -1, 2:].numpy())
        seen.add(x0.shape[1])
    assert seen == {8, 12, 16}
    with pytest.raises(ValueError, match="two multiples"):
        window_batches(dataset, dataset.split()[0], "lengths", 16)


def test_padded_windows_take_any_length_and_hold_the_goal_at_rest(data):
    from ltldog.data.windows import padded_length
    from ltldog.experiments.train import window_batches

    maze, stream = data
    dataset = WindowDataset(stream, maze, knots=16, stride=4)
    rest = dataset.normalizer.normalize(np.zeros(6))
    seen = set()
    for k in range(60):
        x0, cond = window_batches(dataset, dataset.split()[0], "padded", 4)(np.random.default_rng(k), 5)
        last = min(cond.keys() - {0})  # the last real knot: pinned, and every knot after it
        assert sorted(cond) == [0] + list(range(last, x0.shape[1])) and x0.shape[1] == padded_length(last + 1, 4, 16)
        held = x0[:, last + 1:].numpy()
        np.testing.assert_allclose(held[..., 2:4], np.broadcast_to(x0[:, last:last + 1, 2:4].numpy(), held[..., 2:4].shape))
        np.testing.assert_allclose(held[..., :2], np.broadcast_to(rest[:2], held[..., :2].shape), atol=1e-6)
        np.testing.assert_allclose(held[..., 4:], np.broadcast_to(rest[4:], held[..., 4:].shape), atol=1e-6)
        for key in cond:
            np.testing.assert_array_equal(cond[key].numpy(), x0[:, key, 2:].numpy())
        seen.add(last + 1)
    assert seen == set(range(2, 17))
    assert [padded_length(n, 4, 16) for n in (2, 8, 9, 13, 16)] == [8, 8, 12, 16, 16]
    with pytest.raises(ValueError, match="cannot pad"):
        padded_length(17, 4, 16)
