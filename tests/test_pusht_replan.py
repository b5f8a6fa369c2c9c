"""PushT's closed loop with formula progression: one plan is the open loop, progression agrees
with the exact checker, the guide reads what remains, a warm start costs fewer evaluations."""
import numpy as np
import pytest

from ltldog.experiments import pusht_ltl
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_policy import ensure_policy, run_episodes
from ltldog.experiments.pusht_replan import PushTReplan, progressed_episodes
from ltldog.ltl import check, parse, verdict

STARTS = [100000, 100001, 100002]
FORMULAS = [parse(f) for f in ("F p0", "G !p1", "!p1 U (p0 & (!p2 U p3))")]


@pytest.fixture(autouse=True, scope="module")
def own_artifacts(tmp_path_factory):
    """The smoke policy these tests train lives in a cache of their own, not the repository's."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("LTLDOG_ARTIFACTS", str(tmp_path_factory.mktemp("artifacts")))
        yield


@pytest.fixture(scope="module")
def policy():
    return ensure_policy(get_profile("smoke"), "h192", progress=False)


def unguided(calls: list):
    """A guide factory that records the windows it was asked for and guides nothing."""
    def guides(formulas, window):
        calls.append((len(formulas), window))
        return None
    return guides


def test_one_plan_is_the_open_loop(policy):
    closed = progressed_episodes(policy, STARTS, FORMULAS, unguided([]), PushTReplan(period=191, warm_depth=1.0), seed=3)
    opened = run_episodes(policy, STARTS, seed=3)
    np.testing.assert_allclose(closed["states"], opened["states"])
    assert closed["replans"].tolist() == [0, 0, 0]


def test_progression_decides_as_the_exact_checker_and_the_guide_reads_what_remains(policy):
    calls = []
    formulas = FORMULAS + [parse("F (p0 & !p0)"), parse("X p0")]  # never decided / false after one step
    starts = STARTS + STARTS[:2]
    run = progressed_episodes(policy, starts, formulas, unguided(calls), PushTReplan(period=48, warm_depth=0.5), seed=0)
    assert run["states"].shape == (5, 192, 5) and run["replans"].tolist() == [3] * 5
    # each replan's guide reads the planned targets the episode will still execute (index 0 ~ now)
    assert calls[0] == (5, slice(0, 192)) and [w.stop for _, w in calls] == [192, 144, 96, 48]
    assert all(n <= 4 for n, _ in calls[1:])  # "X p0" is false after the first segment: planned unguided
    exact = check(formulas, _labels(run["states"]), pusht_ltl.PROPS)
    for b, (left, decided) in enumerate(zip(run["remaining"], run["decided"])):
        if decided >= 0:
            assert verdict(left) == bool(exact[b]) and 0 < decided <= 191
        else:  # undecided to the end: the last state alone judges what remains
            assert check(left, _labels(run["states"][b, -1:]), pusht_ltl.PROPS) == exact[b]
    assert run["decided"][3] == -1 and run["decided"][4] == 48 and not exact[4]
    with pytest.raises(ValueError, match="period"):
        progressed_episodes(policy, STARTS, FORMULAS, unguided([]), PushTReplan(period=192))


def test_a_warm_start_costs_fewer_denoiser_evaluations(policy):
    cost = {depth: progressed_episodes(policy, STARTS[:1], FORMULAS[:1], unguided([]),
                                       PushTReplan(period=96, warm_depth=depth), seed=0)["evaluations"][0]
            for depth in (0.5, 1.0)}
    assert cost[0.5] < cost[1.0]


def _labels(states):
    import torch

    from ltldog.envs import pusht
    return pusht.label(torch.as_tensor(states[..., :2])).numpy() > 0


def test_the_replan_methods_guide_through_the_closed_loop_and_record_their_cost(policy):
    smoke = get_profile("smoke")
    guidance = pusht_ltl.pusht_guidance("ltldog_s_replan", smoke, "h192", FORMULAS)
    assert isinstance(guidance, pusht_ltl.PushTClosedLoop) and guidance.replan == pusht_ltl.REPLAN["h192"]
    assert guidance.guidance == pusht_ltl.pusht_guidance("ltldog_s", smoke, "h192", FORMULAS)
    trials = pusht_ltl.method_trials(policy, "ltldog_s_replan", guidance, FORMULAS[2:], STARTS[:2], set_name="t")
    assert list(trials.columns) == list(pusht_ltl.TRIAL_COLUMNS) + ["evaluations"] and len(trials) == 2
    assert (trials["evaluations"] > 0).all()
    again = pusht_ltl.method_trials(policy, "ltldog_s_replan", guidance, FORMULAS[2:], STARTS[:2], set_name="t")
    assert again.equals(trials)
