"""The shape-generalisation protocol: disjoint training mixture and evaluation sets, held-out
shapes with operators the mixture lacks, and the Until graph form as a keyed option."""
import pytest

from ltldog.envs import maze2d
from ltldog.experiments.configs import GeneralisationConfig, as_data
from ltldog.experiments.generalisation import shape_sets
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.value_model import Task, value_model_spec
from ltldog.ltl import Always, Eventually, Until
from ltldog.ltl.shapes import until_form


def _operators(formulas):
    return {type(g) for f in formulas for g in f.subformulas()}


def test_the_mixture_and_the_evaluation_sets_share_no_formula():
    profile = get_profile("laptop")
    mixture, sets = shape_sets(profile, maze2d.make("umaze"))
    config = profile.generalisation
    assert len(mixture) == config.train_per_shape * len(config.train_shapes) == len(set(mixture))
    assert sorted(sets) == sorted([f"train:{s}" for s in config.train_shapes] + [f"held_out:{s}" for s in config.test_shapes])
    for name, formulas in sets.items():
        assert len(formulas) == config.test_per_shape and not set(formulas) & set(mixture), name
    assert Always not in _operators(mixture)  # the held-out shapes' G is new to the encoder ...
    assert Always in _operators(sets["held_out:reach_avoid"])
    assert not {Always, Eventually} & _operators(until_form(f) for f in sets["held_out:reach_avoid"])  # ... not in Until form
    assert Until in _operators(until_form(f) for f in mixture)


def test_a_shape_cannot_be_both_trained_and_held_out():
    with pytest.raises(ValueError, match="disjoint"):
        GeneralisationConfig(train_shapes=("until",), test_shapes=("until",))
    with pytest.raises(ValueError, match="unknown"):
        GeneralisationConfig(test_shapes=("loops",))


def test_the_graph_form_is_keyed_only_when_it_is_not_the_default():
    profile = get_profile("smoke")
    task = Task("umaze", "ltl", ())
    default = value_model_spec(profile, task)
    assert "graph_form" not in as_data(default)
    assert as_data(value_model_spec(profile, task, graph_form="until"))["graph_form"] == "until"
    with pytest.raises(ValueError, match="graph_form"):
        value_model_spec(profile, task, graph_form="prefix")


def test_the_posterior_variant_reads_the_regressor_s_value_model_through_the_denoiser():
    from ltldog.experiments.methods import LearnedGuidance, LearnedPosteriorGuidance, guidance

    profile = get_profile("smoke")
    task = Task("umaze", "ltl", ())
    plain, through = guidance("ltldog_r", profile, task), guidance("ltldog_r_posterior", profile, task)
    assert isinstance(plain, LearnedGuidance) and isinstance(through, LearnedPosteriorGuidance)
    assert through.value_model == plain.value_model  # one trained model serves both
    assert through.posterior.recompute and through.posterior.scale == profile.posterior.scale_recompute
    both = guidance("ltldog_r_until_form_posterior", profile, task)
    assert isinstance(both, LearnedPosteriorGuidance)
    assert both.value_model == guidance("ltldog_r_until_form", profile, task).value_model  # the Until-form model


def test_the_build_jobs_make_the_value_models_the_protocol_reads():
    from ltldog.experiments import build
    from ltldog.experiments.generalisation import protocol_profile
    from ltldog.experiments.ltl_table import ltl_task
    from ltldog.experiments.methods import guidance
    from ltldog.experiments.value_model import value_model_folder

    laptop = get_profile("laptop")
    assert not protocol_profile(laptop).value_train.bf16  # the protocol's are fp32 (laptop's own are too)
    for profile in (get_profile("smoke"), laptop):
        protocol, umaze = protocol_profile(profile), maze2d.make("umaze")
        mixture = Task("umaze", "ltl", tuple(shape_sets(protocol, umaze)[0]))
        for job, method, task in [("template:umaze", "ltldog_r", ltl_task(protocol, umaze)),
                                  ("mixture:umaze", "ltldog_r", mixture),
                                  ("mixture_until:umaze", "ltldog_r_until_form", mixture),
                                  ("mixture_atoms:umaze", "ltldog_r_compositional", mixture)]:
            read = value_model_folder(guidance(method, protocol, task).value_model)[0] / "model.pt"
            assert build.artifact_path(profile, job) == read, job
            assert job in build.TABLES["table-generalisation"]


def test_the_compositional_variant_learns_the_mixture_s_atoms_and_covers_the_held_out_shapes():
    from ltldog.experiments.configs import as_data
    from ltldog.experiments.methods import guidance
    from ltldog.ltl.compose import atoms_of

    profile = get_profile("laptop")
    mixture, sets = shape_sets(profile, maze2d.make("umaze"))
    task = Task("umaze", "ltl", tuple(mixture))
    composed = guidance("ltldog_r_compositional", profile, task)
    assert composed.compositional and "compositional" not in as_data(guidance("ltldog_r", profile, task))
    assert list(composed.value_model.targets.formulas) == atoms_of(mixture)
    assert guidance("ltldog_r_compositional_posterior", profile, task).value_model == composed.value_model
    learnt = set(atoms_of(mixture))  # the G shapes' atoms are F's of the visit-all mixture
    for shape in ("always_not", "reach_avoid"):
        assert set(atoms_of(sets[f"held_out:{shape}"])) <= learnt, shape
