"""The rooms: layouts the simulator builds, regions on free cells, the formula kinds, goals and
starts outside the regions, several data streams that no window spans, and the tidy result."""
import numpy as np
import pandas as pd
import pytest
import torch

from ltldog.data.maze2d import concat_streams, generate
from ltldog.data.windows import WindowDataset
from ltldog.envs import maze2d, rooms
from ltldog.envs.control import shortest_cell_path
from ltldog.experiments import maze_planning as mp
from ltldog.experiments.build import parse_job
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.rooms import KINDS, room_formulas, room_goals, room_profile, room_result, rooms_trials
from ltldog.ltl import check


@pytest.mark.parametrize("name", rooms.ROOMS)
def test_room_regions_sit_on_free_cells_and_every_cell_is_reachable(name):
    room = maze2d.make(name)
    assert room.custom_map and len(room.regions) == 3
    for region in room.regions.values():
        assert room.is_free(np.array(region.centre), region.half_size)
    cells = room.free_cells
    assert all(shortest_cell_path(room, cells[0], c) for c in cells)


@pytest.mark.parametrize("name", rooms.ROOMS)
def test_the_simulator_builds_the_room_s_walls(name):
    """The point is placed where asked and cannot be pushed into a wall cell of the room's map."""
    room = maze2d.make(name)
    env = room.env(seed=0)
    try:
        i, j = next((i, j) for i, j in room.free_cells if room.map[i, j + 1] == 1)  # a wall to the east
        start = room.cell_to_xy(i, j)
        obs = env.set_state(np.r_[start, 0.0, 0.0])["observation"]
        assert np.allclose(obs[:2], start)
        for _ in range(100):
            obs = env.step(np.array([1.0, 0.0]))[0]["observation"]
        assert obs[0] > start[0] + 0.2 and room.is_free(obs[:2], 0.09)
    finally:
        env.close()


def test_with_goal_moves_the_goal_and_refuses_a_wall():
    room = maze2d.make("lab")
    moved = room.with_goal((4, 6))
    assert np.allclose(moved.goal_xy, room.d4rl_cell_xy(4, 6)) and not np.allclose(moved.goal_xy, room.goal_xy)
    with pytest.raises(ValueError, match="not a free cell"):
        room.with_goal((0, 0))


def test_the_four_kinds_over_every_pair():
    room = maze2d.make("office")
    sets = room_formulas(room)
    assert {k: len(v) for k, v in sets.items()} == {"always_not": 3, "visit_all": 3, "sequence": 6, "avoid_until": 6}
    props = list(room.regions)
    # door, then seat: satisfies F(door & F seat) and !seat U door, not F(seat & F door), violates G !door
    trace = np.zeros((4, 3), dtype=bool)
    trace[1, props.index("door")] = trace[2, props.index("seat")] = True
    verdict = dict(zip(map(str, sum(sets.values(), [])), check(sum(sets.values(), []), np.repeat(trace[None], 18, 0), props)))
    assert verdict["F (door & F seat)"] and not verdict["F (seat & F door)"]
    assert verdict["!seat U door"] and not verdict["!door U seat"] and not verdict["G !door"]


def test_goals_and_starts_keep_out_of_the_regions():
    profile = get_profile("laptop")
    room = maze2d.make("lab")
    goals = room_goals(profile, room, seed=0)
    region_cells = room.region_cells()
    assert region_cells == {(4, 1), (1, 6), (2, 4)}  # door, kitchen, passage
    assert len(set(goals)) == profile.rooms.goals and not set(goals) & region_cells
    assert goals == room_goals(profile, room, seed=0) != room_goals(profile, room, seed=1)
    starts = mp.random_starts(room, 200, seed=0)
    assert not {tuple(room.xy_to_cell(s[:2])) for s in starts} & region_cells


def test_no_training_window_spans_two_streams():
    room = maze2d.make("lab")
    parts = [generate(room, 600, seed, progress=False) for seed in (0, 1)]
    joined = concat_streams(parts)
    assert len(joined) == 1200 and len(joined.observations) == 1201 and joined.timeouts[599]
    windows = WindowDataset(joined, room, knots=8, stride=4)
    span = 7 * 4
    assert len(windows) > 0
    assert not ((windows.starts < 600) & (windows.starts + span >= 600)).any()


def test_room_profile_and_jobs():
    profile = room_profile(get_profile("laptop"), "office")
    assert profile.data.streams == {"office": (11_000, 107_000, 60_000, 130_000)}
    assert profile.knots("office") == 512 // 16
    assert parse_job("planner:lab") == ("planner", "lab", None)
    with pytest.raises(ValueError, match="bad job"):
        parse_job("regressor:lab")


def test_room_result_groups_kinds_into_the_paper_s_tasks():
    rows = []
    for kind, sat in (("always_not", [1, 1, 0, 1]), ("sequence", [0, 1, 0, 0]), ("visit_all", [1, 1, 1, 1]),
                      ("avoid_until", [0, 0, 0, 0])):
        for k, s in enumerate(sat):
            rows.append({"env": "lab", "method": "ltldog_s", "formulas": kind, "trial": k % 2, "seed": 0,
                         "goal_reached": True, "reward": float(k), "planning_sat": bool(s), "planning_sat_path": bool(s),
                         "rollout_sat": bool(s), "wall_cross": False, "evaluations": 64.0})
    result = room_result(pd.DataFrame(rows)).set_index(["formulas", "metric"])["mean"]
    assert result["avoid", "rollout_sat"] == 75.0
    assert result["temporal", "rollout_sat"] == pytest.approx(100 * 5 / 12)
    assert result["all", "rollout_goal"] == 75.0  # reward > 0 in three of each kind's four


def test_trials_in_worker_processes_match_trials_in_one(tmp_path, monkeypatch):
    """`rooms_trials` over two processes gives the rows of one process, each from its own cache.
    The one process runs at one thread, as the workers do: guided sampling feeds the rounding
    differences of another thread count's reductions back into the plan, so rows would differ."""
    profile = get_profile("smoke")
    frames = {}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        for workers in (1, 2):
            monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / f"artifacts-{workers}"))
            frames[workers] = rooms_trials(profile, ["lab"], ["diffuser", "ltldog_s"], workers=workers)
    finally:
        torch.set_num_threads(threads)
    assert len(frames[1]) == 2 * 18 * profile.rooms.goals * profile.rooms.trials
    assert set(frames[1]["formulas"]) == set(KINDS)
    pd.testing.assert_frame_equal(frames[1], frames[2])
