"""The data expert and the plan-tracking controllers, in real MuJoCo."""
import dataclasses

import numpy as np
import pytest

from ltldog.envs import maze2d
from ltldog.envs.control import WaypointController, cell_distances, rollout, shortest_cell_path
from ltldog.experiments.configs import GENTLE_C2, C2Config


def drive(maze, n_steps, seed):
    """Run the data expert on random goals: states (n+1, 4) and the number of goals reached."""
    rng = np.random.default_rng(seed)
    env = maze.env(seed=seed)
    obs, _ = env.reset(seed=seed)
    state = obs["observation"]
    expert = WaypointController(maze, rng)
    cells = maze.free_cells
    expert.set_goal(maze.cell_to_xy(*cells[rng.integers(len(cells))]), state[:2])
    states, reached, since = [state], [], 0
    for _ in range(n_steps):
        obs, *_ = env.step(expert.action(state))
        state, since = obs["observation"], since + 1
        states.append(state)
        if expert.done(state) or since >= maze.max_episode_steps:
            reached.append(expert.done(state))
            since = 0
            expert.set_goal(maze.cell_to_xy(*cells[rng.integers(len(cells))]), state[:2])
    env.close()
    return np.array(states), reached


@pytest.mark.parametrize("name", maze2d.NAMES)
def test_expert_reaches_its_goals_without_touching_walls(name):
    maze = maze2d.make(name)
    states, reached = drive(maze, 6000, seed=1)
    assert len(reached) >= 15 and np.mean(reached) >= 0.99
    assert maze.is_free(states[:, :2], clearance=maze2d.BALL_RADIUS - 1e-3).all()
    assert np.abs(np.diff(states[:, :2], axis=0)).max() < 0.5


def test_shortest_cell_path():
    large = maze2d.make("large")
    path = shortest_cell_path(large, (1, 1), large.goal_cell)
    assert path[0] == (1, 1) and path[-1] == large.goal_cell
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(path, path[1:]))
    assert all(large.map[c] == 0 for c in path)
    with pytest.raises(ValueError, match="wall"):
        shortest_cell_path(large, (0, 0), large.goal_cell)


@pytest.fixture(scope="module")
def segments():
    maze = maze2d.make("medium")
    states, _ = drive(maze, 3000, seed=4)
    return maze, [states[s : s + 300] for s in (200, 900, 1700)]


def test_cell_distances_are_the_shortest_paths_lengths():
    medium = maze2d.make("medium")
    goal = tuple(medium.goal_cell)
    dist = cell_distances(medium, goal)
    assert set(dist) == set(medium.free_cells)
    assert all(dist[c] == len(shortest_cell_path(medium, c, goal)) - 1 for c in medium.free_cells)
    blocked = cell_distances(medium, goal, blocked=frozenset({(6, 5)}))
    assert (6, 5) not in blocked and all(blocked[c] >= dist[c] for c in blocked)


def test_c1_tracks_a_dataset_segment(segments):
    """Tolerance: C1 stays within 0.3 of the time-aligned waypoint; holding the end of a plan
    that ends in motion it overshoots, but stays within 0.4 (gain 1 brakes slowly)."""
    maze, plans = segments
    for plan in plans:
        ro = rollout(maze, plan, "C1", steps=len(plan) + 50)
        err = np.linalg.norm(ro.states[: len(plan), :2] - plan[:, :2], axis=1)
        assert err.max() < 0.3
        assert np.linalg.norm(ro.states[-50:, :2] - plan[-1, :2], axis=1).max() < 0.4
        assert ro.labels.shape == (len(plan) + 51, 6) and ro.rewards.shape == (len(plan) + 50,)


def test_c2_visits_every_waypoint_in_order(segments):
    """Tolerance: every executed position within 0.2 of the plan's path; ends within 0.1."""
    maze, plans = segments
    for plan in plans:
        ro = rollout(maze, plan, "C2", steps=3 * len(plan))
        d = np.linalg.norm(ro.states[:, None, :2] - plan[None, :, :2], axis=-1).min(1)
        assert d.max() < 0.2
        assert np.linalg.norm(ro.states[-1, :2] - plan[-1, :2]) < 0.1


def test_rollout_reward_and_score_at_the_goal():
    maze = maze2d.make("umaze")
    plan = np.tile(np.r_[maze.goal_xy, 0.0, 0.0], (10, 1))
    ro = rollout(maze, plan, "C1")
    assert ro.total_reward == maze.max_episode_steps
    assert ro.score == pytest.approx(100 * (300 - 23.85) / (161.86 - 23.85))


def test_rollout_rejects_bad_input():
    maze = maze2d.make("umaze")
    with pytest.raises(ValueError, match="unknown controller"):
        rollout(maze, np.zeros((5, 4)), "C3")
    with pytest.raises(ValueError, match=r"\(H, 4\)"):
        rollout(maze, np.zeros((5, 2)))


def expert_path_to_goal(maze, start_cell, seed=0):
    """The data expert's states from the centre of `start_cell` to the maze goal: a feasible plan."""
    env = maze.env(seed=seed)
    env.reset(seed=seed)
    state = env.set_state(np.r_[maze.cell_to_xy(*start_cell), 0.0, 0.0])["observation"]
    expert = WaypointController(maze, np.random.default_rng(seed))
    expert.set_goal(maze.goal_xy, state[:2])
    states = [state]
    while not expert.done(states[-1]) and len(states) < 2000:
        states.append(env.step(expert.action(states[-1]))[0]["observation"])
    env.close()
    return np.array(states)


def test_the_tables_c2_law_reaches_the_goal_on_a_feasible_plan_and_the_gentle_one_does_not():
    """C2 with the tables' gains (C2Config) ends at the goal of the expert's own path, in the
    episode of U-Maze, tracking it within 0.2; the gentle law (p_gain 10) arrives too late."""
    maze = maze2d.make("umaze")
    plan = expert_path_to_goal(maze, (3, 1))
    assert len(plan) < maze.max_episode_steps
    law, gentle = C2Config(), GENTLE_C2
    runs = {g: rollout(maze, plan, "C2", **dataclasses.asdict(g)) for g in (law, gentle)}
    ends = {g: np.linalg.norm(r.states[-1, :2] - maze.goal_xy) for g, r in runs.items()}
    assert ends[law] < 0.5 and ends[gentle] > 0.5
    assert runs[law].total_reward > runs[gentle].total_reward
    track = np.linalg.norm(runs[law].states[:, None, :2] - plan[None, :, :2], axis=-1).min(1)
    assert track.max() < 0.2
