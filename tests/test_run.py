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
