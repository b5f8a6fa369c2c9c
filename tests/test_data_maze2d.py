"""Regenerated Maze2d streams and their Minari round trip."""
import numpy as np
import pytest

from ltldog.data.maze2d import Stream, generate, load_stream, save_minari
from ltldog.envs import maze2d


@pytest.fixture(scope="module")
def umaze_stream():
    return maze2d.make("umaze"), generate(maze2d.make("umaze"), 8000, seed=3, progress=False)


@pytest.mark.parametrize("name", ["medium", "large"])
def test_stream_stays_in_free_space_and_moves_smoothly(name):
    maze = maze2d.make(name)
    s = generate(maze, 4000, seed=0, progress=False)
    assert s.observations.shape == (4001, 4) and s.actions.shape == (4000, 2)
    assert maze.is_free(s.observations[:, :2], clearance=maze2d.BALL_RADIUS - 1e-3).all()
    assert np.abs(np.diff(s.observations[:, :2], axis=0)).max() < 0.5
    assert np.abs(s.actions).max() <= 1.0


def test_stream_reaches_its_goals(umaze_stream):
    maze, s = umaze_stream
    ends = np.flatnonzero(s.timeouts)
    reached = np.linalg.norm(s.observations[ends + 1, :2] - s.goals[ends], axis=1) <= 0.1
    assert len(ends) > 50 and reached.mean() >= 0.99
    # a goal is pursued unchanged between switches
    for sl in s.episodes()[:-1]:
        assert (s.goals[sl] == s.goals[sl.start]).all()


def test_generation_is_seeded():
    maze = maze2d.make("umaze")
    a, b = (generate(maze, 500, seed=9, progress=False) for _ in range(2))
    np.testing.assert_array_equal(a.observations, b.observations)
    c = generate(maze, 500, seed=10, progress=False)
    assert not np.array_equal(a.observations, c.observations)


def test_minari_round_trip(umaze_stream, tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    maze, s = umaze_stream
    dataset = save_minari(s, maze, "ltldog/umaze-test-v0", seed=3)
    assert dataset.total_steps == len(s) and dataset.total_episodes == len(s.episodes())
    back = load_stream("ltldog/umaze-test-v0")
    assert isinstance(back, Stream)
    np.testing.assert_allclose(back.observations, s.observations)
    np.testing.assert_allclose(back.actions, s.actions, rtol=1e-6)  # stored as float32
    np.testing.assert_allclose(back.goals, s.goals)
    np.testing.assert_array_equal(back.timeouts[:-1], s.timeouts[:-1])


def test_bad_sizes():
    with pytest.raises(ValueError, match="n_steps"):
        generate(maze2d.make("umaze"), 0, seed=0)


def test_save_minari_writes_under_the_artifact_folder_unless_told_otherwise(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "artifacts"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("MINARI_DATASETS_PATH", raising=False)
    maze = maze2d.make("umaze")
    stream = generate(maze, 300, seed=0, progress=False)
    save_minari(stream, maze, "ltldog/readme-example-v0")
    assert (tmp_path / "artifacts" / "minari" / "ltldog" / "readme-example-v0").is_dir()
    assert not (tmp_path / "home").exists()
    np.testing.assert_allclose(load_stream("ltldog/readme-example-v0").observations, stream.observations)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "elsewhere"))
    save_minari(stream, maze, "ltldog/readme-example-v0")
    assert (tmp_path / "elsewhere" / "ltldog" / "readme-example-v0").is_dir()
