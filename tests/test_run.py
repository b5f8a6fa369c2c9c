"""Run.with_profile: the planners already loaded are shared only under the same planner sections."""
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.run import Run

SMOKE = get_profile("smoke")


def test_with_profile_shares_planners_only_when_their_sections_agree():
    run = Run(SMOKE)
    run._planners[("umaze", None)] = sentinel = object()
    other_values = run.with_profile(SMOKE.override(value_train={"bf16": not SMOKE.value_train.bf16}))
    assert other_values.planner("umaze") is sentinel and other_values.profile.value_train.bf16 != SMOKE.value_train.bf16
    other_sampling = run.with_profile(SMOKE.override(sampling={"sampling_steps": 3}))
    assert other_sampling._planners == {} and run._planners[("umaze", None)] is sentinel


def test_a_replanner_is_shared_only_with_a_profile_of_the_same_replanner():
    from ltldog.experiments.planner import planner_folder, replanning_profile

    tuned = SMOKE.override(replan={"goal_knots": "lengths", "fine_tune": 3})
    run = Run(tuned)
    run._planners[("umaze", planner_folder(replanning_profile(tuned), "umaze")[0].name)] = sentinel = object()
    assert run.planner("umaze", replanning=True) is sentinel
    retuned = run.with_profile(tuned.override(replan={"fine_tune": 5}))  # the planner sections agree
    assert retuned._planners is run._planners
    assert ("umaze", planner_folder(replanning_profile(retuned.profile), "umaze")[0].name) not in retuned._planners
