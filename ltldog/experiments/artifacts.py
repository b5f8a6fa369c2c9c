"""The artifact cache: datasets and checkpoints on disk, keyed by the config that made them.

An artifact lives under `ltldog.paths.artifacts()` at a path that carries a short hash of
its config, and stores the config itself; `ensure_*` returns a cached artifact or builds
it (with a progress bar), writing atomically with an integrity record (`ltldog.integrity`),
so an interrupted build leaves nothing half-written and a damaged file is found and rebuilt. A stored config that differs from the one
asked for is refused with the keys that differ.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import uuid
from pathlib import Path
from typing import Any, Iterator

from .. import __version__
from ..integrity import usable, verified_file, verify
from ..paths import artifacts
from . import seeds
from .configs import artifact_identity, config_hash, for_maze
from .profiles import Profile

MINARI_NAMESPACE = "ltldog"


class ArtifactMismatch(RuntimeError):
    """A cached artifact was made by a different config than the one asked for."""


def config_diff(stored: dict, wanted: dict) -> list[str]:
    """Human-readable differences `key: stored -> wanted`."""
    keys = sorted(set(stored) | set(wanted))
    return [f"{k}: {stored.get(k, '<missing>')!r} -> {wanted.get(k, '<missing>')!r}"
            for k in keys if stored.get(k) != wanted.get(k)]


def check_config(stored: dict, wanted: dict, where: Path) -> None:
    diff = config_diff(stored, wanted)
    if diff:
        raise ArtifactMismatch(
            f"artifact {where} was made by a different config ({'; '.join(diff)}); "
            "delete it or point LTLDOG_ARTIFACTS elsewhere to rebuild")


def build_command(profile: Profile, job: str) -> str:
    """The shell command that builds artifact job `job` (see `ltldog.experiments.build`)."""
    return f"python -m ltldog.experiments.build {job} --profile {profile.name}"


def load_checkpoint(path: Path, config: dict | None = None, *, rebuild: str | None = None) -> dict:
    """A saved model dict (loaded with weights_only=True) after checking its integrity record
    (`DamagedArtifact`, naming `rebuild`, if it is damaged), refused if `config` is given and
    differs from its stored config (compared as JSON, so tuples and lists are alike)."""
    import torch

    verify(path, rebuild)
    state = torch.load(path, weights_only=True)
    if config is not None:
        canonical = lambda c: json.loads(json.dumps(c))  # noqa: E731
        check_config(canonical(state["config"]), canonical(config), path)
    return state


def _lock_file(target: Path) -> Path:
    locks = artifacts() / ".locks"
    locks.mkdir(parents=True, exist_ok=True)
    return locks / f"{target.parent.name}-{target.name}.lock"


@contextlib.contextmanager
def build_lock(target: Path) -> Iterator[None]:
    """Hold an exclusive lock on artifact `target` (a file under `<artifacts>/.locks`) while it
    is checked and built, so that processes sharing the cache (table shards) build it once:
    the second waits, then finds it cached. No-op where `fcntl` is missing (Windows)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover
        yield
        return
    with open(_lock_file(target), "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


@contextlib.contextmanager
def try_lock(target: Path) -> Iterator[bool]:
    """`build_lock` without waiting: yields True while holding it, False if someone else (this
    process included) holds it now."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover
        yield True
        return
    with open(_lock_file(target), "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def dataset_identity(profile: Profile, maze_name: str, seed: int) -> dict[str, Any]:
    """What the Maze2d stream of (profile, maze, seed) is made from."""
    return artifact_identity("maze2d-stream", maze=maze_name, data=for_maze(profile.data, maze_name), seed=seed)


def dataset_folder(profile: Profile, maze_name: str, seed: int = 0) -> Path:
    """The Minari dataset folder of (profile, maze, seed)."""
    name = f"maze2d-{maze_name}-{config_hash(dataset_identity(profile, maze_name, seed))}-v0"
    return artifacts() / "minari" / MINARI_NAMESPACE / name


def ensure_dataset(profile: Profile, maze_name: str, seed: int = 0, *, progress: bool = True):
    """The Maze2d stream for (profile, maze, seed), generated and stored with Minari if missing;
    the expert draws from the seed stream `data` of the maze (`seeds`).

    Stored as Minari dataset `ltldog/maze2d-<maze>-<hash>-v0` under `<artifacts>/minari`, its
    config beside it in `config.json`.
    """
    config = dataset_identity(profile, maze_name, seed)
    folder = dataset_folder(profile, maze_name, seed)
    name = folder.name
    with build_lock(folder):
        if usable(folder, build_command(profile, f"data:{maze_name}"), folder=True):
            return _load_dataset(folder, name, config)
        _build_dataset(folder, name, config, maze_name, seeds.stream(seed, "data", maze_name), progress)
        return _load_dataset(folder, name, config)  # as stored (float32 actions), cold or cached


def _load_dataset(folder: Path, name: str, config: dict):
    from ..data.maze2d import load_stream, minari_home

    check_config(json.loads((folder / "config.json").read_text())["config"], config, folder)
    with minari_home(folder.parent.parent):
        return load_stream(f"{MINARI_NAMESPACE}/{name}")


def _build_dataset(folder: Path, name: str, config: dict, maze_name: str, seed: int, progress: bool) -> None:
    from ..data.maze2d import concat_streams, generate, minari_home, save_minari
    from ..envs import maze2d

    root = folder.parent.parent
    world = maze2d.make(maze_name)
    lengths = config["data"].get("streams") or [config["data"]["steps"]]
    parts = [generate(world, n, seed if k == 0 else seeds.stream(seed, "data", "stream", k), noise=config["data"]["noise"],
                      progress=progress) for k, n in enumerate(lengths)]
    stream = concat_streams(parts)
    staging = root / f".staging-{uuid.uuid4().hex[:8]}"
    try:
        with minari_home(staging):
            save_minari(stream, world, f"{MINARI_NAMESPACE}/{name}", seed=seed)
        built = staging / MINARI_NAMESPACE / name
        (built / "config.json").write_text(json.dumps({"config": config, "ltldog": __version__}, indent=1))
        with verified_file(folder) as tmp:
            os.replace(built, tmp)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
