"""LTLDoG on PushT: the formula sets and their two readings, the authors' inflated radius,
the verdicts on executed positions, and a guide that moves plans toward its formula."""
import numpy as np
import pytest
import torch

from ltldog.envs import pusht
from ltldog.experiments import pusht_ltl
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_policy import ensure_policy
from ltldog.ltl import authors_formulas, check, parse


@pytest.fixture(autouse=True, scope="module")
def own_artifacts(tmp_path_factory):
    """The smoke policy these tests train lives in a cache of their own, not the repository's."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("LTLDOG_ARTIFACTS", str(tmp_path_factory.mktemp("artifacts")))
        yield


def visits(*cells: str, steps: int = 6) -> np.ndarray:
    """A bool trace (steps, 4): region `cells[k]` true at step k + 1 (nothing at step 0)."""
    trace = np.zeros((steps, 4), dtype=bool)
    for k, name in enumerate(cells):
        trace[k + 1, pusht_ltl.PROPS.index(name)] = True
    return trace


def test_the_avoidance_sets_differ_only_in_how_the_pair_formulas_read():
    intended, authors = pusht_ltl.avoidance_formulas(), pusht_ltl.avoidance_formulas("authors")
    assert len(intended) == len(authors) == 10 and intended[:4] == authors[:4]
    trace = visits("p1")  # p1 entered at step 1, p0 never
    assert [bool(check(f, trace, pusht_ltl.PROPS)) for f in (intended[4], authors[4])] == [False, True]
    assert check(intended[4], visits("p2"), pusht_ltl.PROPS) and check(authors[4], visits("p2"), pusht_ltl.PROPS)
    assert str(intended[4]) == "G (!p0 & !p1)"
    with pytest.raises(ValueError, match="reading"):
        pusht_ltl.avoidance_formulas("literal")


def test_the_temporal_split_is_the_authors():
    train, held = pusht_ltl.temporal_formulas()
    assert (len(train), len(held)) == (30, 6) and train + held == authors_formulas("pusht_until")


def test_the_authors_radius_inflates_the_circles_to_about_230_px():
    policy = ensure_policy(get_profile("smoke"), "h16", progress=False)
    action = policy.normalizer["action"]
    centre = np.array(pusht.REGIONS["p0"].centre)
    offsets = torch.tensor([[d, 0.0] for d in (0.0, 10.0, 100.0, 200.0, 300.0)], dtype=torch.float64)
    xy = torch.as_tensor(centre) + offsets
    true = pusht.label(xy)[:, 0]
    inflated = pusht_ltl.authors_margins(xy, action)[:, 0]
    assert (true > 0).tolist() == [True, True, False, False, False]
    assert (inflated > 0).tolist() == [True, True, True, True, False]
    expected = abs(float(action.normalize(np.array([20.0, 20.0]))[0])) * (action.high[0] - action.low[0]) / 2
    assert 200 < expected < 260


def test_verdicts_read_the_executed_agent_positions():
    states = np.zeros((2, 5, 5))
    states[:, :, :2] = [50.0, 50.0]  # far from every region
    states[1, 2, :2] = pusht.REGIONS["p1"].centre  # row 1 passes through p1
    formulas = [parse("G !p1"), parse("G !p1")]
    out = pusht_ltl.verdicts(states, formulas)
    assert out["exact"].tolist() == [True, False] and out["dtl"].tolist() == [True, False]


class NoNoise(torch.nn.Module):
    """A denoiser that predicts no noise: x0 is x_t rescaled, so the guide alone shapes the plan."""

    def __init__(self) -> None:
        super().__init__()
        self.unused = torch.nn.Parameter(torch.zeros(()))

    def forward(self, x, t, condition):
        return torch.zeros_like(x) + 0.0 * self.unused


def test_ltldog_s_moves_plans_into_the_region_its_formula_asks_for():
    from ltldog.experiments.pusht_policy import H16, DiffusionPolicy
    from ltldog.models.diffusion import GaussianDiffusion

    normalizer = ensure_policy(get_profile("smoke"), "h16", progress=False).normalizer
    diffusion = GaussianDiffusion(NoNoise(), knots=16, observation_dim=0, action_dim=2, n_diffusion_steps=20,
                                  prediction="epsilon")
    policy = DiffusionPolicy(diffusion, normalizer, H16)
    formulas = [parse("F p2")] * 8  # reach p2 within the planned window
    history = pusht.lowdim_obs(np.stack([pusht.initial_state(s, "ltl") for s in range(100000, 100008)])[:, None]
                               .repeat(2, 1))
    value = pusht_ltl.target_value(policy, formulas)
    settings = pusht_ltl.PushTGuidance(scale=0.01, n_guide_steps=5, recompute=True)
    values = {}
    for name, guide in (("plain", None), ("guided", pusht_ltl.posterior_guide(policy, formulas, settings))):
        plans = policy.act(history, guide, generator=torch.Generator().manual_seed(0))
        values[name] = value(torch.as_tensor(normalizer["action"].normalize(plans), dtype=torch.float32))
    assert (values["plain"] < 0).all() and (values["guided"] > 0).sum() >= 3
    assert values["guided"].mean() > values["plain"].mean() + 2.0, values


def test_a_column_in_parts_resumes_from_the_parts_it_has(monkeypatch):
    policy = ensure_policy(get_profile("smoke"), "h16", progress=False)
    formulas, starts = [parse("G !p0"), parse("F p1"), parse("G !p2")], [100000, 100001]
    guidance = pusht_ltl.PushTGuidance(scale=0.1, n_guide_steps=1)
    whole = pusht_ltl.method_trials(policy, "ltldog_s", guidance, formulas, starts, set_name="parts", part_formulas=2)
    assert whole["formula"].tolist() == [0, 0, 1, 1, 2, 2] and whole["start"].tolist() == starts * 3
    path = pusht_ltl.trials_path(policy.identity, policy.sampling_steps, "ltldog_s", guidance, formulas, starts,
                                 set_name="parts", part_formulas=2)
    assert path != pusht_ltl.trials_path(policy.identity, policy.sampling_steps, "ltldog_s", guidance, formulas,
                                         starts, set_name="parts")
    parts = sorted(path.parent.glob("pusht-parts-part*-ltldog_s-*.csv"))
    assert len(parts) == 2
    path.unlink()  # interrupted after its parts: the column is put together without stepping an episode
    monkeypatch.setattr(pusht_ltl, "episode_trials", lambda *a, **k: pytest.fail("stepped episodes again"))
    again = pusht_ltl.method_trials(policy, "ltldog_s", guidance, formulas, starts, set_name="parts", part_formulas=2)
    assert again.equals(whole)
    assert pusht_ltl.trial_set(get_profile("smoke"), "until-train").parts("ltldog_s") == 6
    assert pusht_ltl.trial_set(get_profile("smoke"), "until-train").parts("diffusion_policy") is None


def test_a_second_process_shares_a_columns_parts(monkeypatch):
    """`share_parts` steps the parts nobody holds, last first; the column's own run then steps
    only what is left and puts the parts together (episodes stand in: the locking is tested)."""
    from ltldog.experiments.artifacts import build_lock

    smoke = get_profile("smoke")
    formulas = (parse("G !p0"), parse("F p1"), parse("G !p2"))
    trial = pusht_ltl.TrialSet("share", "h16", formulas, formulas, (100000, 100001), part_formulas=1)
    policy = ensure_policy(smoke, "h16", progress=False)
    guidance = pusht_ltl.pusht_guidance("ltldog_s", smoke, "h16", formulas)
    stepped = []

    def episodes(policy, formulas, starts, *, guidance, seed=0, progress=False):
        stepped.append(list(formulas))
        n = len(formulas) * len(starts)
        return {"formula": np.repeat(np.arange(len(formulas)), len(starts)), "start": np.tile(starts, len(formulas)),
                "score": np.full(n, seed % 97 / 97), "sat_exact": np.ones(n, bool), "sat_dtl": np.ones(n, bool),
                "seconds_sampling": np.zeros(n)}

    monkeypatch.setattr(pusht_ltl, "episode_trials", episodes)
    parts = pusht_ltl._parts(formulas, trial.name, 0, 1)
    paths = [pusht_ltl._part_path(policy, "ltldog_s", guidance, trial.starts, part) for part in parts]
    with build_lock(paths[2]):  # the column's own process is stepping its last part
        assert pusht_ltl.share_parts(smoke, trial, "ltldog_s") == 2  # the share takes the other two
    assert [p.exists() for p in paths] == [True, True, False] and stepped == [[formulas[1]], [formulas[0]]]
    column = pusht_ltl.set_trials(smoke, trial, "ltldog_s")
    assert stepped[2:] == [[formulas[2]]]  # only the part nobody had stepped
    assert column["formula"].tolist() == [0, 0, 1, 1, 2, 2] and column["start"].tolist() == [100000, 100001] * 3
    assert column["score"].nunique() == 3  # each part its own noise stream, as when one process steps them all
    assert pusht_ltl.share_parts(smoke, trial, "ltldog_s") == 0  # nothing left to share
    assert pusht_ltl.share_parts(smoke, trial, "diffusion_policy") == 0  # an unguided column has no parts
