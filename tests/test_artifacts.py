import json

import numpy as np
import pytest

from ltldog.experiments import artifacts
from ltldog.integrity import DamagedArtifact, record_folder, record_path, verified_file, verify
from ltldog.experiments.profiles import PROFILES, get_profile


@pytest.fixture
def store(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path))
    return tmp_path


def test_get_profile_lists_known_names():
    assert get_profile("laptop").name == "laptop"
    with pytest.raises(ValueError, match=r"known profiles: \['laptop', 'paper', 'smoke'\]"):
        get_profile("huge")
    assert PROFILES["paper"].data.steps["large"] == 4_000_000


def test_profile_overrides_name_their_section_and_field():
    smoke = get_profile("smoke")
    changed = smoke.override(sampling={"sampling_steps": 4})
    assert changed.sampling.sampling_steps == 4 and smoke.sampling.sampling_steps is None
    with pytest.raises(ValueError, match="unknown profile section 'samplng'"):
        smoke.override(samplng={"sampling_steps": 4})
    with pytest.raises(ValueError, match=r"unknown fields \['steps'\] of profile section 'sampling'"):
        smoke.override(sampling={"steps": 4})


def test_keys_follow_exactly_the_sections_an_artifact_is_built_from():
    from ltldog.experiments.planner import planner_folder

    smoke = get_profile("smoke")
    key = lambda p: (artifacts.dataset_folder(p, "umaze"), planner_folder(p, "umaze")[0])  # noqa: E731
    assert key(smoke.override(sampling={"sampling_steps": 4}))[1] == key(smoke)[1]  # not in the planner
    more_data = key(smoke.override(data={"noise": 0.5}))
    assert more_data[0] != key(smoke)[0] and more_data[1] != key(smoke)[1]  # the planner reads the data
    other_maze = smoke.override(planner={"horizon_steps": {**smoke.planner.horizon_steps, "large": 128}})
    assert key(other_maze) == key(smoke)  # another maze's entry
    assert key(smoke.override(planner={"dim": 16}))[0] == key(smoke)[0]


def test_ensure_dataset_builds_once_then_reuses(store):
    profile = get_profile("smoke")
    first = artifacts.ensure_dataset(profile, "umaze", seed=0, progress=False)
    folders = list((store / "minari" / "ltldog").iterdir())
    assert len(folders) == 1 and (folders[0] / "config.json").exists()
    assert not [p for p in (store / "minari").iterdir() if p.name.startswith(".staging")]
    again = artifacts.ensure_dataset(profile, "umaze", seed=0, progress=False)
    np.testing.assert_allclose(again.observations, first.observations)
    other = artifacts.ensure_dataset(profile, "umaze", seed=1, progress=False)
    assert len(list((store / "minari" / "ltldog").iterdir())) == 2
    assert not np.allclose(other.observations[:100], first.observations[:100])


def test_a_mismatched_artifact_is_refused(store):
    profile = get_profile("smoke")
    artifacts.ensure_dataset(profile, "umaze", seed=0, progress=False)
    (folder,) = (store / "minari" / "ltldog").iterdir()
    meta = json.loads((folder / "config.json").read_text())
    meta["config"]["data"]["noise"] = 0.5
    (folder / "config.json").write_text(json.dumps(meta))
    record_folder(folder)  # a sound dataset of another config, not a damaged one
    with pytest.raises(artifacts.ArtifactMismatch, match=r"'noise': 0.5.*'noise': 0.0"):
        artifacts.ensure_dataset(profile, "umaze", seed=0, progress=False)


def test_verified_file_leaves_nothing_on_failure_and_a_record_on_success(tmp_path):
    target = tmp_path / "x.bin"
    with pytest.raises(RuntimeError):
        with verified_file(target) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    with verified_file(target) as tmp:
        tmp.write_bytes(b"whole")
    assert target.read_bytes() == b"whole" and sorted(tmp_path.iterdir()) == [target, record_path(target)]
    verify(target)
    target.write_bytes(b"whale")  # same size, other bytes
    with pytest.raises(DamagedArtifact, match="SHA-256 differs"):
        verify(target)


def _build_once(target: str, log: str) -> None:
    from pathlib import Path

    with artifacts.build_lock(Path(target)):
        if not Path(target).exists():
            with open(log, "a") as fh:
                fh.write("built\n")
            import time

            time.sleep(0.5)
            Path(target).write_text("done")


def test_processes_sharing_the_cache_build_an_artifact_once(store):
    import multiprocessing

    target, log = store / "thing", store / "log"
    ctx = multiprocessing.get_context("spawn")
    jobs = [ctx.Process(target=_build_once, args=(str(target), str(log))) for _ in range(3)]
    for job in jobs:
        job.start()
    for job in jobs:
        job.join(30)
    assert [job.exitcode for job in jobs] == [0, 0, 0]
    assert log.read_text() == "built\n" and target.read_text() == "done"
