import dataclasses
import itertools

import numpy as np
import pytest

from conftest import AUTHORS_FORMULAS
from ltldog.ltl import formula_set, get_sampler, parse, split
from ltldog.ltl import syntax as S

P6 = [f"p{i}" for i in range(6)]


def test_seeds_reproduce_and_differ():
    assert formula_set("Until_1_2_1_1", P6, 50, seed=1) == formula_set("Until_1_2_1_1", P6, 50, seed=1)
    assert formula_set("Until_1_2_1_1", P6, 50, seed=1) != formula_set("Until_1_2_1_1", P6, 50, seed=2)


def test_maze2d_set_has_the_authors_two_shapes():
    formulas = formula_set("Until_1_2_1_1", P6, 200, seed=0)
    assert len(set(formulas)) == 200
    shapes = {f.skeleton for f in formulas}
    assert shapes == {parse("!a U b").skeleton, parse("!a U (b & (!c U d))").skeleton}
    assert all(len(set(f.leaves)) == len(f.leaves) for f in formulas)  # no repeated props
    train, test = split(formulas)
    assert (len(train), len(test)) == (160, 40) and train + test == formulas


def test_authors_formulas_are_all_in_the_sampler_support():
    support = set(formula_set("Until_1_2_1_1", P6, 390, seed=0))
    authors = {parse(line) for line in AUTHORS_FORMULAS.read_text().splitlines() if line.strip()}
    assert authors <= support


@pytest.mark.parametrize(
    "sampler_id, props",
    [("Until_1_2_1_1", P6), ("Until_1_2_1_1", P6[:4]), ("Until_1_1_1_2", P6[:4]),
     ("Default", P6[:4]), ("Eventually_1_2_1_1", P6[:3]), ("Eventually_1_2_1_2", P6[:3]),
     ("Sequence_1_3", P6[:3]), ("Sequence_2_2_OR_Sequence_1_1", P6[:3])],
)
def test_count_equals_exhaustive_draw(sampler_id, props):
    sampler = get_sampler(sampler_id, props)
    rng = np.random.default_rng(0)
    seen = {sampler.sample(rng) for _ in range(20 * sampler.count + 1000)}
    assert len(seen) <= sampler.count  # the support is no larger than the count ...
    complete = formula_set(sampler_id, props, sampler.count, seed=3)  # ... and no smaller
    assert len(set(complete)) == sampler.count and seen <= set(complete)


def test_until_counts():
    assert get_sampler("Until_1_2_1_1", P6).count == 390  # 30 one-level + 360 two-level
    assert get_sampler("Until_1_2_1_1", P6[:4]).count == 36  # PushT's full set


def test_impossible_set_is_an_error_not_a_loop():
    with pytest.raises(ValueError, match="only 390 distinct"):
        formula_set("Until_1_2_1_1", P6, 391, seed=0)


def test_sampler_ids():
    u = get_sampler("Until_1_3_1_2", [f"p{i}" for i in range(12)])
    assert (u.levels, u.conjunctions) == ((1, 3), (1, 2))
    e = get_sampler("Eventually_1_5_1_4", P6)
    assert (e.levels, e.conjunctions) == ((1, 5), (1, 4))
    with pytest.raises(ValueError, match="needs 12 propositions"):
        get_sampler("Until_1_3_1_2", P6)
    with pytest.raises(ValueError, match="unknown sampler"):
        get_sampler("Forever_1_2", P6)
    with pytest.raises(ValueError, match="takes 4 numbers"):
        get_sampler("Until_1_2", P6)
    with pytest.raises(ValueError, match="integers"):
        get_sampler("Until_a_b_c_d", P6)


def test_eventually_samples_follow_the_template():
    rng = np.random.default_rng(5)
    sampler = get_sampler("Eventually_1_4_1_3", P6)
    for _ in range(200):
        f = sampler.sample(rng)
        conjuncts = []
        while isinstance(f, S.And):  # ('and', new, previous)
            conjuncts.append(f.left)
            f = f.right
        conjuncts.append(f)
        assert 1 <= len(conjuncts) <= 3
        for task in conjuncts:
            steps = []
            while True:
                assert isinstance(task, S.Eventually)
                if isinstance(task.arg, S.And):
                    steps.append(task.arg.left)
                    task = task.arg.right
                else:
                    steps.append(task.arg)
                    break
            assert 1 <= len(steps) <= 4
            for prev, cur in itertools.pairwise(steps):
                assert not set(prev.props) & set(cur.props)


def test_the_shipped_authors_sets_parse_in_their_order():
    from ltldog.ltl import authors_formulas

    maze = authors_formulas("maze2d_until")
    assert maze == [parse(line) for line in AUTHORS_FORMULAS.read_text().splitlines() if line.strip()]
    assert len(authors_formulas("pusht_until")) == 36 and len(authors_formulas("pusht_avoid")) == 10
    assert set(authors_formulas("pusht_until")) == set(formula_set("Until_1_2_1_1", P6[:4], 36, seed=0))
    with pytest.raises(ValueError, match="known: .*maze2d_until"):
        authors_formulas("maze3d")


def test_the_evaluation_set_is_the_authors_split_by_default():
    from ltldog.envs import maze2d
    from ltldog.experiments.ltl_table import evaluation_formulas
    from ltldog.experiments.profiles import get_profile
    from ltldog.ltl import authors_formulas

    theirs, umaze = authors_formulas("maze2d_until"), maze2d.make("umaze")
    laptop = evaluation_formulas(get_profile("laptop"), umaze)
    assert laptop["train"] == theirs[:160] and laptop["test"] == theirs[160:]
    assert all(" & " in str(f) for f in laptop["test"])  # their held-out formulas are all two-level
    smoke = evaluation_formulas(get_profile("smoke"), umaze)  # 10: the first 8 of theirs, then 2 held out
    assert smoke["train"] == theirs[:8] and smoke["test"] == theirs[160:162]
    sampled = get_profile("laptop").override(evaluation={"formula_set": dataclasses.replace(
        get_profile("laptop").evaluation.formula_set, source="sampler")})
    drawn = evaluation_formulas(sampled, umaze)
    assert len(drawn["train"]) == 160 and len(drawn["test"]) == 40 and drawn["train"] != theirs[:160]
    too_many = get_profile("laptop").override(evaluation={"formula_set": dataclasses.replace(
        get_profile("laptop").evaluation.formula_set, n=300)})
    with pytest.raises(ValueError, match="cannot take 240 and 60"):
        evaluation_formulas(too_many, umaze)
