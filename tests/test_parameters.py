"""Notebook parameter checking: names a papermill-injected cell sets that the notebook lacks."""
import pytest

from ltldog.experiments.parameters import UnknownParameter, assigned_names, check_parameters, unknown_parameters

PARAMS = 'profile = "laptop"\nseed = 0\nmethods: list = ["diffuser"]  # a comment\n'


def test_assigned_names_reads_plain_annotated_and_tuple_assignments():
    assert assigned_names(PARAMS + "a, b = 1, 2\n") == ["profile", "seed", "methods", "a", "b"]


def test_an_injected_unknown_name_is_found_and_explained():
    history = ["", "import x", PARAMS, '# Parameters\nprofil = "smoke"\nseed = 3\n', "check()"]
    assert unknown_parameters(history) == (["profil"], ["profile", "seed", "methods"])
    with pytest.raises(UnknownParameter, match=r"'profil' \(did you mean 'profile'\?\); this notebook's "
                                               r"parameters are profile, seed, methods"):
        check_parameters({"In": history, "profile": "laptop"})


def test_known_names_pass_and_a_bad_profile_is_refused():
    history = ["", PARAMS, '# Parameters\nprofile = "smoke"\n']
    check_parameters({"In": history, "profile": "smoke"})
    check_parameters({"profile": "smoke"})  # run by hand: no injected cell, nothing to check
    with pytest.raises(ValueError, match="unknown profile 'huge'"):
        check_parameters({"In": history, "profile": "huge"})


def test_command_line_field_overrides_parse_as_literals_and_refuse_a_bare_name():
    from ltldog.experiments.profiles import get_profile, parse_fields

    fields = parse_fields(["down_dims=(32, 64, 128)", "demos='expert'", "bf16=0"])
    assert fields == {"down_dims": (32, 64, 128), "demos": "expert", "bf16": False}
    assert get_profile("laptop").override(policy={"down_dims": fields["down_dims"]}).policy.down_dims == (32, 64, 128)
    with pytest.raises(ValueError, match="FIELD=VALUE"):
        parse_fields(["batch_size"])
