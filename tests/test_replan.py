"""Closed-loop execution with formula progression (smoke planner): without replans it is the
open-loop rollout; with them, progression agrees with the checker on the executed trace, a
warm start visits fewer reverse steps, and the costs are counted."""
import numpy as np
import pytest
import torch

from ltldog.experiments import maze_planning as mp
from ltldog.experiments.methods import guidance, method_guides
from ltldog.experiments.planner import ensure_planner
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.replan import EvaluationCounter, ReplanConfig, replan_episodes, shifted
from ltldog.guidance import sample
from ltldog.ltl import holds, parse

SMOKE = get_profile("smoke")
FORMULAS = [parse(t) for t in ("F p0 & G !p1", "!p2 U p3", "G !p0", "F (p1 & F p4)")]


@pytest.fixture(scope="module")
def planner(tmp_path_factory):
    with pytest.MonkeyPatch.context() as m:
        m.setenv("LTLDOG_ARTIFACTS", str(tmp_path_factory.mktemp("cache")))
        yield ensure_planner(SMOKE, "umaze", progress=False)


def unguided(planner, formulas):
    return None


def test_without_replans_it_is_the_open_loop_rollout(planner):
    starts = mp.random_starts(planner.maze, 3, seed=0)
    out = replan_episodes(planner, starts, FORMULAS[:3], unguided, ReplanConfig(period=300), seed=4)
    assert out.replans == 0 and out.states.shape == (3, 301, 4)
    rolled = mp.execute(planner.maze, planner.plan(starts, seed=4), stride=planner.stride)
    np.testing.assert_allclose(out.states, np.stack([r.states for r in rolled]), atol=1e-4)
    np.testing.assert_allclose(out.rewards.sum(1), [r.total_reward for r in rolled])


def test_replanning_progresses_the_formulas_exactly_and_counts_its_cost(planner):
    starts = mp.random_starts(planner.maze, 8, seed=1)
    formulas = [FORMULAS[i % 4] for i in range(8)]
    guides = lambda now, fs: method_guides(guidance("ltldog_s", SMOKE, None), now, fs, progress=False)[0]  # noqa: E731
    out = replan_episodes(planner, starts, formulas, guides, ReplanConfig(period=40, warm_depth=0.5), seed=2,
                          steps=160)
    assert out.replans == 3  # 160 steps in periods of 40
    props = list(planner.maze.regions)
    for b in range(8):  # the formula left after the last period judged on the final state
        assert holds(out.remaining[b], out.labels[b, -1:] > 0, props) == out.satisfied[b]
    open_loop = EvaluationCounter(planner)
    planner.plan(starts, guides(planner, formulas), seed=2)
    open_loop.close()
    per_plan = open_loop.rows / 8
    assert per_plan < out.evaluations <= per_plan * (1 + 3 * 0.5) + 1e-9
    assert out.seconds > 0 and set(out.decided[out.decided >= 0]) <= {40, 80, 120, 160}  # segment ends


def test_replans_sample_their_own_number_of_candidates(planner):
    """`ReplanConfig.candidates`: the first plan keeps the selection's candidates, the replans
    sample that many (0: the same)."""
    from ltldog.experiments.planner import Selection

    starts = mp.random_starts(planner.maze, 2, seed=4)
    formulas = [parse("F (p0 & p1)"), parse("F (p1 & p2)")]  # disjoint regions: open to the end
    for replanned, expected in ((0, [3, 3, 3]), (2, [3, 2, 2])):
        seen = []
        select = lambda now, fs: Selection(3, lambda index: (seen.append(len(index)) or  # noqa: E731
                                                             (lambda x: -planner.world(x)[:, -1, 0])))
        replan_episodes(planner, starts, formulas, unguided, ReplanConfig(period=40, candidates=replanned),
                        seed=0, steps=120, selects=select)
        assert [n // 2 for n in seen] == expected  # candidates x the 2 open episodes' rows
    with pytest.raises(ValueError, match="candidates"):
        ReplanConfig(candidates=-1)


def test_a_warm_start_visits_the_steps_below_its_depth_and_bad_starts_are_named(planner):
    cond = planner.conditions(mp.random_starts(planner.maze, 2, seed=3))
    init = planner.normalised(planner.plan(mp.random_starts(planner.maze, 2, seed=3), seed=0))
    counter = EvaluationCounter(planner)
    sample(planner.diffusion, cond, init=init, init_step=3, generator=torch.Generator().manual_seed(0))
    counter.close()
    assert counter.rows == 2 * 4  # steps 3, 2, 1, 0 of 8
    with pytest.raises(ValueError, match="warm start"):
        sample(planner.diffusion, cond, init=init[:, :3], init_step=3)
    with pytest.raises(ValueError, match="multiple of the planner's stride"):
        replan_episodes(planner, cond[0].numpy(), FORMULAS[:2], unguided, ReplanConfig(period=6), seed=0)


def test_shifted_plans_keep_their_length():
    plans = np.arange(5)[None, :, None] * np.ones((2, 5, 4))
    np.testing.assert_array_equal(shifted(plans, 2)[0, :, 0], [2, 3, 4, 4, 4])
    np.testing.assert_array_equal(shifted(plans, 9)[0, :, 0], [4, 4, 4, 4, 4])


def test_the_remaining_horizon_shrinks_to_the_episode_end(planner):
    from ltldog.experiments.replan import remaining_knots

    assert remaining_knots(300, 4, 64, 4) == 64 and remaining_knots(40, 4, 64, 4) == 12
    assert remaining_knots(3, 16, 16, 4) == 8 and remaining_knots(64, 16, 16, 4) == 8
    # rounded down, the plan ends within the remaining steps (never below two multiples)
    assert remaining_knots(204, 16, 16, 4, up=False) == 12 and (12 - 1) * 16 <= 204
    assert remaining_knots(300, 16, 16, 4, up=False) == 16 and remaining_knots(40, 16, 16, 4, up=False) == 8
    assert planner.with_knots(8).plan(mp.random_starts(planner.maze, 2, seed=0), seed=0).shape == (2, 8, 4)
    starts = mp.random_starts(planner.maze, 2, seed=5)
    out = replan_episodes(planner, starts, FORMULAS[:2], unguided, ReplanConfig(period=40, horizon="remaining"),
                          seed=0, steps=120)
    assert out.states.shape == (2, 121, 4) and out.replans == 2
    with pytest.raises(ValueError, match="horizon"):
        ReplanConfig(horizon="forever")


def test_the_pinned_horizon_keeps_the_length_and_ends_the_plan_at_the_goal(planner):
    pinned = planner.with_goal_at(3)
    starts = mp.random_starts(planner.maze, 2, seed=0)
    cond = pinned.conditions(starts)
    assert sorted(cond) == [0, 3] and pinned.knots == planner.knots
    plans = pinned.plan(starts, seed=0)
    np.testing.assert_allclose(plans[:, 3, :2], np.broadcast_to(planner.maze.goal_xy, (2, 2)), atol=1e-5)
    assert pinned.positions(pinned.normalised(plans)).shape == (2, 4, 2)  # formula values end at the goal
    assert planner.with_goal_at(planner.knots - 1).goal_knot is None
    with pytest.raises(ValueError, match="goal knot"):
        planner.with_goal_at(planner.knots)
    out = replan_episodes(planner, starts, FORMULAS[:2], unguided, ReplanConfig(period=40, horizon="pinned"),
                          seed=0, steps=120)
    assert out.states.shape == (2, 121, 4) and out.replans == 2


def test_closed_loop_methods_are_table_rows_with_their_cost(planner, tmp_path, monkeypatch):
    from ltldog.experiments.configs import FormulaSetConfig
    from ltldog.experiments.ltl_table import maze_trials, table
    from ltldog.experiments.run import Run

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    profile = SMOKE.override(evaluation={"formula_set": FormulaSetConfig(n=5)}, replan={"period": 160})
    monkeypatch.setattr(Run, "planner", lambda self, maze_name, replanning=False: planner)
    rows = maze_trials(Run(profile, progress=False), "umaze", ["ltldog_s_recompute", "ltldog_s_replan"],
                       formula_sets=("train",), n_trials=1)
    by = rows.groupby("method")
    assert list(by.size()) == [4, 4] and (by["evaluations"].mean()["ltldog_s_replan"] > by["evaluations"].mean()["ltldog_s_recompute"])
    same = rows[rows.method == "ltldog_s_recompute"].reset_index(), rows[rows.method == "ltldog_s_replan"].reset_index()
    assert (same[0]["wall_cross"] == same[1]["wall_cross"]).all()  # the first plan: the same guide, starts and noise
    assert set(table(rows)["metric"]) >= {"rollout_sat", "reward", "evaluations"}
    with pytest.raises(ValueError, match="closed loop with controller C1"):
        maze_trials(Run(profile, progress=False), "umaze", ["ltldog_s_replan"], formula_sets=("train",), controller="C2")


def test_decided_formulas_are_replanned_unguided(planner):
    starts = mp.random_starts(planner.maze, 3, seed=6)
    guides = lambda now, fs: method_guides(guidance("ltldog_s", SMOKE, None), now, fs, progress=False)[0]  # noqa: E731
    out = replan_episodes(planner, starts, [parse("true"), parse("false"), parse("p0 | !p0")], guides,
                          ReplanConfig(period=40), seed=0, steps=80)
    assert list(out.satisfied) == [True, False, True] and list(out.decided) == [40, 40, 40]
    kept = replan_episodes(planner, starts, [parse("true"), parse("false"), parse("p0 | !p0")], guides,
                           ReplanConfig(period=40, decided="keep"), seed=0, steps=80)
    assert list(kept.satisfied) == [True, False, True] and kept.evaluations < out.evaluations
    np.testing.assert_array_equal(kept.states[:, :41], out.states[:, :41])  # the same first plans
    assert not np.allclose(kept.states[:, 41:], out.states[:, 41:])  # then the kept plans, not new ones
    with pytest.raises(ValueError, match="decided"):
        ReplanConfig(decided="stop")


def test_arrival_replans_only_where_a_plan_length_meets_the_first_plans_arrival():
    from types import SimpleNamespace

    from ltldog.experiments.replan import _horizon

    planner = SimpleNamespace(knots=16, stride=16, knot_multiple=4, with_knots=lambda k: k)
    lengths = {t: _horizon(planner, "arrival", 300, t) for t in range(0, 300, 32)}
    # the first plan arrives at step 240: 12 knots from step 64, 8 from 128; no other length fits
    assert lengths == {0: 16, 32: None, 64: 12, 96: None, 128: 8, 160: None, 192: None, 224: None, 256: None, 288: None}


def test_rounded_arrival_replans_every_period_near_the_first_plans_arrival():
    from types import SimpleNamespace

    from ltldog.experiments.replan import _horizon

    planner = SimpleNamespace(knots=16, stride=16, knot_multiple=4, with_knots=lambda k: k)
    lengths = {t: _horizon(planner, "arrival_rounded", 300, t) for t in range(0, 300, 32)}
    # arrival at 240 (first plan): rounded up while that ends by step 300, else none fits
    assert lengths == {0: 16, 32: 16, 64: 12, 96: 12, 128: 8, 160: 8, 192: None, 224: None, 256: None, 288: None}


def test_padded_arrival_replans_every_period_with_the_goal_held_after_the_arrival():
    from types import SimpleNamespace

    from ltldog.experiments.replan import _horizon

    class Fake(SimpleNamespace):
        def with_knots(self, k):
            return Fake(knots=k, stride=self.stride, knot_multiple=self.knot_multiple, goal=k - 1, hold=False)

        def with_goal_at(self, knot, hold=False):
            return Fake(knots=self.knots, stride=self.stride, knot_multiple=self.knot_multiple, goal=knot, hold=hold)

    planner = Fake(knots=16, stride=16, knot_multiple=4)
    got = {t: _horizon(planner, "arrival_padded", 300, t) for t in range(0, 300, 32)}
    got = {t: None if p is None else (p.knots, p.goal, p.hold) for t, p in got.items()}
    # the first plan arrives at step 240: every replan before it plans exactly the knots left
    # (14 from step 32: goal at knot 13, padded to 16 with the goal held), none after it
    assert got == {0: (16, 15, False), 32: (16, 13, True), 64: (12, 11, False), 96: (12, 9, True),
                   128: (8, 7, False), 160: (8, 5, True), 192: (8, 3, True), 224: (8, 1, True),
                   256: None, 288: None}


def test_a_held_goal_is_pinned_at_every_knot_after_it_and_replans_run(planner):
    held = planner.with_goal_at(3, hold=True)
    starts = mp.random_starts(planner.maze, 2, seed=0)
    cond = held.conditions(starts)
    assert sorted(cond) == [0] + list(range(3, planner.knots)) and held.goal_index == 3
    plans = held.plan(starts, seed=0)
    np.testing.assert_allclose(plans[:, 3:, :2], np.broadcast_to(planner.maze.goal_xy, (2, planner.knots - 3, 2)),
                               atol=1e-5)
    assert not planner.with_goal_at(planner.knots - 1, hold=True).hold_goal
    out = replan_episodes(planner, starts, FORMULAS[:2], unguided, ReplanConfig(period=planner.stride * 2,
                          horizon="arrival_padded"), seed=0, steps=120)
    assert out.states.shape == (2, 121, 4) and out.replans >= 1


@pytest.mark.parametrize("method", ["ltldog_s_path", "ltldog_s_tracked"])
def test_the_trace_methods_guide_by_the_value_of_their_trace(planner, method):
    """Their guides read the plan's path or C1's tracked execution of it (not the knots), to
    the profile's margin, and plan through the same loop."""
    starts = mp.random_starts(planner.maze, 4, seed=3)
    formulas = [parse("F p0"), parse("!p1 U p0"), parse("G !p2"), parse("F p3")]
    settings = guidance(method, SMOKE, None)
    guide = method_guides(settings, planner, formulas, progress=False)[0](np.arange(4))
    assert settings.trace == method.split("_")[-1] and guide.margin == SMOKE.posterior.trace_margin > 0
    x0 = planner.normalised(planner.plan(starts, seed=5))
    rows = torch.arange(4)
    own = [planner.formula_value(f, trace=settings.trace)(x0[i:i + 1]) for i, f in enumerate(formulas)]
    torch.testing.assert_close(guide.value_fn(x0, rows), torch.cat(own))
    assert not torch.equal(guide.value_fn(x0, rows), planner.formula_value(formulas)(x0, rows))
    assert np.isfinite(planner.plan(starts, lambda index: guide, seed=5)).all()


def test_closed_loop_rows_plan_with_the_replan_sections_planner(tmp_path, monkeypatch):
    from ltldog.experiments.configs import FormulaSetConfig
    from ltldog.experiments.ltl_table import maze_trials, replanning_planner
    from ltldog.experiments.run import Run

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    profile = SMOKE.override(evaluation={"formula_set": FormulaSetConfig(n=5)},
                             replan={"goal_knots": "lengths", "horizon": "arrival"})
    run = Run(profile, progress=False)
    goal_knots = lambda p: p.identity["planner"].get("goal_knots", "last")  # noqa: E731 (left out at its default)
    assert goal_knots(replanning_planner(run, "umaze")) == "lengths" and goal_knots(run.planner("umaze")) == "last"
    plain = Run(SMOKE.override(evaluation={"formula_set": FormulaSetConfig(n=5)}))
    assert replanning_planner(plain, "umaze") is plain.planner("umaze")
    methods = ["ltldog_s_tracked", "ltldog_s_tracked_replan", "ltldog_s_tracked_select", "ltldog_s_tracked_select_replan"]
    rows = maze_trials(run, "umaze", methods, formula_sets=("train",), n_trials=1)
    assert set(rows.method) == set(methods) and rows.rollout_sat.notna().all()
    cost = rows.groupby("method").evaluations.mean()
    k = profile.posterior.candidates
    assert k > 1 and cost["ltldog_s_tracked_select"] > 0.8 * k * cost["ltldog_s_tracked"]  # k candidates a start
    assert cost["ltldog_s_tracked_select_replan"] > cost["ltldog_s_tracked_replan"]


def test_a_planner_trained_on_padded_windows_replans_at_every_period(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    padded = ensure_planner(SMOKE.override(planner={"goal_knots": "padded"}), "umaze", progress=False)
    assert padded.identity["planner"]["goal_knots"] == "padded"
    starts = mp.random_starts(padded.maze, 2, seed=1)
    out = replan_episodes(padded, starts, FORMULAS[:2], unguided,
                          ReplanConfig(period=padded.stride, horizon="arrival_padded"), seed=0, steps=padded.stride * 4)
    assert out.replans == 3 and np.isfinite(out.states).all()


def test_the_first_plan_can_come_from_the_profiles_planner(tmp_path, monkeypatch):
    """`replan.first_plan="planner"`: each closed-loop episode starts from the open-loop plan (the
    profile's planner, the same noise and guide), and only its replans come from the replanning
    planner; a first planner of another length is refused."""
    from ltldog.experiments.configs import FormulaSetConfig
    from ltldog.experiments.ltl_table import maze_trials
    from ltldog.experiments.run import Run

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    replan = {"goal_knots": "lengths", "horizon": "arrival"}
    profile = SMOKE.override(evaluation={"formula_set": FormulaSetConfig(n=5)}, replan={**replan, "first_plan": "planner"})
    run = Run(profile, progress=False)
    rows = maze_trials(run, "umaze", ["ltldog_s_tracked", "ltldog_s_tracked_replan"], formula_sets=("train",), n_trials=1)
    open_loop, closed = (rows[rows.method == m].reset_index(drop=True) for m in ("ltldog_s_tracked", "ltldog_s_tracked_replan"))
    for column in ("planning_sat", "wall_cross", "goal_reached"):  # judged on the first plans
        np.testing.assert_array_equal(open_loop[column], closed[column])
    assert (closed.evaluations > open_loop.evaluations).all()  # the first plan's rows are counted too
    with pytest.raises(ValueError, match="first_plan"):
        ReplanConfig(first_plan="open")
    planner = run.planner("umaze")
    shorter = planner.with_knots(planner.knots - planner.knot_multiple)
    with pytest.raises(ValueError, match="first planner plans"):
        replan_episodes(planner, mp.random_starts(planner.maze, 1, seed=0), FORMULAS[:1], unguided, ReplanConfig(),
                        seed=0, first_planner=shorter)
