"""Parallel artifact builds: each job once, through the cache, in one-thread workers."""
import os

import pytest

from ltldog.experiments import build
from ltldog.experiments.profiles import get_profile


def test_jobs_are_checked():
    assert build.parse_job("planner:medium") == ("planner", "medium", None)
    assert build.parse_job("regressor:umaze") == ("regressor", "umaze", None)  # the profile's pool
    assert build.parse_job("avoid:large:mean") == ("avoid", "large", "mean")
    assert build.parse_job("policy:h192") == ("policy", "h192", None)
    assert build.parse_job("trials:until-test:ltldog_r") == ("trials", "until-test", "ltldog_r")
    assert build.parse_job("trials:until-train:ltldog_r:share") == ("trials-share", "until-train", "ltldog_r")
    for bad in ("trials:avoid", "trials:until:ltldog_s", "trials:avoid:ltldog_x", "trials:avoid:ltldog_s:mean",
                "planner", "trainer:umaze", "planner:huge", "avoid:umaze", "regressor:umaze:sum",
                "planner:umaze:mean", "regressor:umaze:meanmax:x", "policy:h32", "policy:umaze", "policy:h16:mean"):
        with pytest.raises(ValueError, match="bad job"):
            build.parse_job(bad)
    for job in (job for jobs in build.TABLES.values() for job in jobs):  # every table's jobs parse
        build.parse_job(job)
    assert all(build.parse_job(job)[2] == "mean" for job in build.TABLES["table3-pooling"])


def test_a_replanner_job_builds_the_closed_loops_planner():
    """`replanner:MAZE` names the planner the closed loop plans with (`replan.goal_knots`), a
    cache entry of its own beside the profile's planner."""
    from ltldog.experiments.planner import planner_folder

    laptop = get_profile("laptop")
    assert build.parse_job("replanner:large") == ("replanner", "large", None)
    replanning = laptop.override(planner={"goal_knots": laptop.replan.goal_knots})
    assert build.artifact_path(laptop, "replanner:medium") == planner_folder(replanning, "medium")[0] / "model.pt"
    path = build.artifact_path(laptop, "replanner:large")  # fine-tuned from the planner (replan.fine_tune)
    assert path != planner_folder(replanning, "large")[0] / "model.pt"
    assert path != build.artifact_path(laptop, "planner:large")
    assert build.cost(laptop, "replanner:medium") == build.cost(laptop, "planner:medium")
    assert build.cost(laptop, "replanner:large") < build.cost(laptop, "planner:large")  # a fine-tune
    with pytest.raises(ValueError, match="bad job"):
        build.parse_job("replanner:umaze:mean")


def test_a_fine_tuned_replanner_starts_from_the_open_loop_planners_weights(tmp_path, monkeypatch):
    """`replan.fine_tune`: the replanner trains from the planner's EMA weights; at a zero rate
    it keeps them exactly, and its cache key names the planner it started from."""
    import torch

    from ltldog.experiments.planner import ensure_planner, planner_folder, replanning_profile

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    smoke = get_profile("smoke").override(replan={"goal_knots": "lengths", "fine_tune": {"umaze": 3}},
                                          planner_train={"lr": 0.0})
    planner = ensure_planner(smoke, "umaze", progress=False)
    replanning = replanning_profile(smoke)
    tc = replanning.planner_train
    assert (tc.steps["umaze"], tc.cooldown["umaze"], tc.warmup["umaze"]) == (3, 3, 0)
    assert tc.warm_from["umaze"] == planner_folder(smoke, "umaze")[0].name
    replanner = ensure_planner(replanning, "umaze", progress=False)
    kept = torch.load(planner_folder(replanning, "umaze")[0] / "model.pt", weights_only=True)
    assert kept["warm_start"] == planner_folder(smoke, "umaze")[0].name
    for (name, a), b in zip(planner.diffusion.state_dict().items(), replanner.diffusion.state_dict().values()):
        assert torch.equal(a, b), name
    unrelated = smoke.override(replan={"fine_tune": 0})
    assert planner_folder(replanning_profile(unrelated), "umaze")[0] != planner_folder(replanning, "umaze")[0]


def test_build_trains_missing_artifacts_in_workers_once(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    jobs = ["planner:umaze", "regressor:umaze"]
    smoke = get_profile("smoke")
    assert not any(build.artifact_path(smoke, job).exists() for job in jobs)
    done = build.build("smoke", jobs + ["planner:umaze"], workers=2)
    assert sorted(done) == sorted(jobs) and all(build.artifact_path(smoke, job).exists() for job in jobs)
    assert len(list((tmp_path / "minari" / "ltldog").iterdir())) == 1  # one dataset for both jobs
    assert "OMP_NUM_THREADS" not in os.environ
    stamps = [build.artifact_path(smoke, job).stat().st_mtime_ns for job in jobs]
    assert build.build("smoke", jobs, workers=2) == {}
    assert [build.artifact_path(smoke, job).stat().st_mtime_ns for job in jobs] == stamps


def test_pusht_policies_build_through_the_policy_cache(tmp_path, monkeypatch):
    """`make fig-pusht-policy`'s artifacts step trains the policies the notebook then finds."""
    from ltldog.experiments.pusht_policy import policy_folder

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    smoke = get_profile("smoke")
    jobs = build.TABLES["fig-pusht-policy"]
    assert sorted(build.build("smoke", jobs, workers=2)) == sorted(jobs)
    assert all(build.artifact_path(smoke, job) == policy_folder(smoke, job.split(":")[1])[0] / "model.pt" for job in jobs)
    assert build.build("smoke", jobs) == {}


def test_a_methods_guidance_follows_only_the_settings_it_uses():
    """Retuning the profile's value-net pooling changes LTLDoG-R's guidance settings (and so its
    trials' key), not Diffuser's, nor those of a method that names its own pooling; LTLDoG-S's
    scale moves LTLDoG-S only."""
    from ltldog.envs import maze2d
    from ltldog.experiments.configs import config_hash
    from ltldog.experiments.ltl_table import ltl_task
    from ltldog.experiments.methods import guidance

    laptop = get_profile("laptop")
    task = ltl_task(laptop, maze2d.make("umaze"))
    key = lambda p, m: config_hash(guidance(m, p, task))  # noqa: E731
    flat = laptop.override(value={"pool": "flatten"})
    assert key(laptop, "diffuser") == key(flat, "diffuser")
    assert key(laptop, "ltldog_r_meanpool") == key(flat, "ltldog_r_meanpool")
    assert key(laptop, "ltldog_r") != key(flat, "ltldog_r") and key(laptop, "classifier") != key(flat, "classifier")
    louder = laptop.override(posterior={"scale": 20.0})
    assert key(laptop, "ltldog_s") != key(louder, "ltldog_s")
    assert key(laptop, "ltldog_s_recompute") == key(louder, "ltldog_s_recompute")
    assert key(laptop, "ltldog_r") == key(louder, "ltldog_r")
    wider = laptop.override(posterior={"trace_margin": 0.2})
    assert key(laptop, "ltldog_s_path") != key(wider, "ltldog_s_path")
    assert key(laptop, "ltldog_s_recompute") == key(wider, "ltldog_s_recompute")
    path = guidance("ltldog_s_tracked", laptop, task)
    assert path.trace == "tracked" and path.margin == laptop.posterior.trace_margin and path.recompute
    assert key(laptop, "ltldog_s_tracked_walls") != key(laptop, "ltldog_s_tracked")


def test_a_damaged_artifact_counts_as_missing(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    smoke = get_profile("smoke")
    assert build.build("smoke", ["planner:umaze"]) and not build.build("smoke", ["planner:umaze"])
    path = build.artifact_path(smoke, "planner:umaze")
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.warns(UserWarning, match="damaged artifact .*model.pt.*moved to"):
        assert list(build.build("smoke", ["planner:umaze"])) == ["planner:umaze"]


def test_make_lab_allows_root_only_for_root():
    import subprocess
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    out = subprocess.run(["make", "-n", "-C", str(repo), "lab", "STAMP=/dev/null", "LAB_OVERRIDES=/dev/null"],
                         capture_output=True, text=True, check=True).stdout
    (line,) = [l for l in out.splitlines() if "jupyter lab" in l]
    assert ("--allow-root" in line) == (os.getuid() == 0)


def test_pusht_trials_build_in_workers_guided_first_and_the_table_reads_them(tmp_path, monkeypatch):
    """`make table2`'s artifacts step steps each method's episodes once, where the notebook finds them."""
    from ltldog.experiments import pusht_ltl

    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    smoke = get_profile("smoke")
    jobs = ["trials:until-test:diffusion_policy", "trials:until-test:ltldog_s"]
    assert sorted(jobs, key=lambda j: -build.cost(smoke, j))[0].endswith("ltldog_s")  # guided first
    assert max(build.cost(smoke, j) for j in jobs) < 0 < build.cost(smoke, "policy:h192")  # after the policies
    assert sorted(build.build("smoke", jobs, workers=2)) == sorted(jobs)
    trial = pusht_ltl.trial_set(smoke, "until-test")
    assert len(trial.formulas) == 6 and trial.task == "h192" and len(trial.training) == 30
    monkeypatch.setattr(pusht_ltl, "episode_trials", lambda *a, **k: pytest.fail("stepped again"))
    for job in jobs:
        frame = pusht_ltl.set_trials(smoke, trial, job.split(":")[2])
        assert len(frame) == 6 * len(trial.starts) and frame["score"].between(0, 1).all()
        assert build.artifact_path(smoke, job).exists()
    assert build.build("smoke", jobs) == {}


def test_a_spare_worker_shares_a_guided_column_in_parts():
    smoke = get_profile("smoke")
    jobs = ["trials:until-train:ltldog_r", "trials:until-train:diffusion_policy", "trials:until-test:ltldog_s"]
    assert build._shares(smoke, jobs) == ["trials:until-train:ltldog_r:share"]  # the only column in parts
    share = "trials:until-train:ltldog_r:share"
    assert build.artifact_path(smoke, share) == build.artifact_path(smoke, jobs[0])  # its work ends in the column
    queue = build._queue(smoke, jobs, workers=2)  # the guided columns, the unguided one, then the share
    assert queue == [jobs[0], jobs[2], jobs[1], share] and build._queue(smoke, jobs, workers=1) == queue[:3]
