"""Maze2d geometry, regions, labelling and the D4RL task wrapper (real MuJoCo)."""
import numpy as np
import pytest
import torch

from ltldog.envs import maze2d
from ltldog.ltl import check, evaluate, parse

MAZES = [maze2d.make(n) for n in maze2d.NAMES]


@pytest.mark.parametrize("maze", MAZES, ids=lambda m: m.name)
def test_coordinate_round_trips(maze):
    rng = np.random.default_rng(0)
    xy = rng.uniform(-maze.cols / 2, maze.cols / 2, (100, 2))
    np.testing.assert_allclose(maze.d4rl_to_xy(maze.xy_to_d4rl(xy)), xy)
    v = rng.normal(size=(100, 2))
    np.testing.assert_allclose(maze.d4rl_to_xy_vector(maze.xy_to_d4rl_vector(v)), v)
    for i, j in maze.free_cells:
        assert tuple(maze.xy_to_cell(maze.cell_to_xy(i, j))) == (i, j)
        # D4RL puts the centre of cell (i, j) at qpos (i - 0.2, j - 0.2)
        np.testing.assert_allclose(maze.d4rl_to_xy([i - 0.2, j - 0.2]), maze.cell_to_xy(i, j))


def test_known_cell_positions():
    # measured in gymnasium-robotics (reference/environments-and-data.md §2)
    assert np.allclose(maze2d.make("umaze").cell_to_xy(1, 1), (-1, 1))
    assert np.allclose(maze2d.make("medium").cell_to_xy(1, 1), (-2.5, 2.5))
    assert np.allclose(maze2d.make("large").cell_to_xy(1, 1), (-4.5, 3.0))


@pytest.mark.parametrize("maze", MAZES, ids=lambda m: m.name)
def test_regions_lie_in_free_space(maze):
    """Centres are free and most of each square is reachable by the ball's centre.

    The authors' squares are in D4RL's frame, 0.2 off the cell centres, so in U-Maze and
    Large they reach up to the walls; at least 60% of every square stays reachable.
    """
    grid = np.stack(np.meshgrid(np.linspace(-1, 1, 41), np.linspace(-1, 1, 41)), -1).reshape(-1, 2)
    for region in {**maze.regions, **maze.avoid_regions}.values():
        assert maze.is_free(np.array(region.centre)), region
        points = np.array(region.centre) + 0.999 * region.half_size * grid
        assert maze.is_free(points, clearance=maze2d.BALL_RADIUS).mean() > 0.6, region
    assert list(maze.regions) == [f"p{k}" for k in range(6)]
    assert bool(maze.avoid_regions) == (maze.name == "large")


def test_avoidance_blocks_leave_the_goal_reachable():
    from ltldog.envs.control import shortest_cell_path

    large = maze2d.make("large")
    blocked = {tuple(large.xy_to_cell(r.centre)) for r in large.avoid_regions.values()}
    walled = large.map.copy()
    for c in blocked:
        walled[c] = 1
    maze = maze2d.Maze("large", large.env_id, walled, large.goal_cell, 800, {}, {})
    for cell in large.free_cells:
        if cell not in blocked:
            assert shortest_cell_path(maze, cell, large.goal_cell)[-1] == large.goal_cell
    xs = [large.avoid_regions[n].centre[0] for n in ("pl", "pm", "pr")]
    assert xs == sorted(xs)  # named left to right


def test_label_signs_inside_outside_and_on_the_border():
    maze = maze2d.make("medium")
    r = maze.regions["p2"]
    c, h = np.array(r.centre), r.half_size
    points = torch.tensor(np.array([c, c + [h / 2, -h / 2], c + [h, 0], c + [0, -h], c + [2 * h, 0],
                                    c + [h + 1e-3, h / 2]]))
    m = maze.label(points)[:, 2]
    assert m[0] == pytest.approx(h) and m[1] > 0
    assert m[2] == pytest.approx(0, abs=1e-12) and m[3] == pytest.approx(0, abs=1e-12)
    assert m[4] < 0 and m[5] < 0
    assert maze.label(points).shape == (6, 6)


def test_label_feeds_the_ltl_core_differentiably():
    maze = maze2d.make("umaze")
    p = [maze.regions[n].centre for n in ("p2", "p5", "p0")]
    path = torch.tensor(np.linspace(p[0], p[1], 20).tolist() + np.linspace(p[1], p[2], 20).tolist(),
                        requires_grad=True)
    values = maze.label(path)  # (T, 6)
    props = list(maze.regions)
    f = parse("!p3 U (p5 & (!p2 U p0))")
    # passing through p3 on the way to p5 violates the formula
    assert not check(f, values.detach().numpy() > 0, props)
    g = parse("F (p5 & F p0)")
    assert check(g, values.detach().numpy() > 0, props)
    value = evaluate(g, values, props)
    value.backward()
    assert value > 0 and torch.isfinite(path.grad).all() and path.grad.abs().sum() > 0


def test_env_has_d4rl_goal_reward_and_state_setting():
    maze = maze2d.make("umaze")
    env = maze.env(seed=0)
    obs, _ = env.reset(seed=1)
    assert np.allclose(obs["desired_goal"], maze.goal_xy)
    obs = env.set_state(np.r_[maze.goal_xy + [0.48, 0.0], 0.0, 0.0])
    _, reward, _, _, info = env.step(np.zeros(2))
    assert reward == 1.0 and info["success"]  # D4RL's 0.5 radius, not gymnasium's 0.45
    env.set_state(np.r_[maze.goal_xy + [0.0, -0.6], 0.0, 0.0])
    _, reward, _, _, _ = env.step(np.zeros(2))
    assert reward == 0.0
    env.close()


def test_unknown_maze():
    with pytest.raises(ValueError, match="unknown maze 'tiny'"):
        maze2d.make("tiny")


def test_d4rl_starts_are_free_and_jittered():
    maze = maze2d.make("medium")
    rng = np.random.default_rng(0)
    starts = np.array([maze.d4rl_start(rng) for _ in range(500)])
    assert maze.is_free(starts[:, :2], clearance=maze2d.BALL_RADIUS).all()
    cells = maze.xy_to_cell(starts[:, :2])
    offsets = starts[:, :2] - np.array([maze.d4rl_cell_xy(*c) for c in cells])
    assert np.abs(offsets).max() <= 0.1 and np.abs(offsets).max() > 0.09
    assert 0.08 < starts[:, 2:].std() < 0.12
    assert len({tuple(c) for c in cells}) == len(maze.free_cells)
