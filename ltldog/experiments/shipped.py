"""Trained weights kept in the repository: 16-bit EMA copies of cached models, with a manifest.

A shelf is a folder holding `manifest.json` and one `<folder name>.pt` per model, named after
the cache folder it came from (`diffuser-large-<hash>`: the hash is the model's config key).
`ltldog/weights/` is the shelf the pipeline uses by default: `ensure_planner` restores a model
from it, instead of training, when the key matches (set `LTLDOG_SHIPPED=0` to train anyway).
`benchmarks/state/` is the shelf of trainings still under way: a run that is longer than one
session goes on from its latest shelved EMA weights (`warm_start`; `warm_weights` also looks
among the shipped weights, so a cool-down of a shipped model starts from it).

A shelved file is the cache's `model.pt` with the EMA weights in float16 and the losses
thinned; restoring it writes a float32 `model.pt` back into the cache (atomically), so all
later loading is the ordinary path. The manifest records per file its config identity, the
steps, the hardware and command that trained it, its checks (e.g. reach / cross) and sha256.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings
from pathlib import Path
from typing import Sequence

import torch

from ..envs.rooms import ROOMS
from ..integrity import digest, verified_file
from ..paths import REPO
from .configs import as_data, config_hash
from .train import shorter_run, sibling_runs, starts, without_steps

WEIGHTS = REPO / "ltldog" / "weights"
TRAINING_STATE = REPO / "benchmarks" / "state"


def machine() -> str:
    """This machine in words: its CPU model (Linux) or architecture, and its core count."""
    try:
        names = [line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                 if line.startswith("model name")]
    except OSError:
        names = []
    return f"{names[0] if names else platform.machine()}, {os.cpu_count()} cores"


def enabled() -> bool:
    """Whether shipped weights are used (`LTLDOG_SHIPPED`, default "1")."""
    return os.environ.get("LTLDOG_SHIPPED", "1").strip().lower() not in ("0", "false", "no")


def manifest(shelf: Path | None = None) -> dict[str, dict]:
    """{file name: entry} of `shelf` (default: the shipped weights; {} when it has none)."""
    path = Path(shelf or WEIGHTS) / "manifest.json"
    return json.loads(path.read_text()) if path.exists() else {}


def _write_manifest(shelf: Path, entries: dict[str, dict]) -> None:
    with verified_file(Path(shelf) / "manifest.json", record=False) as tmp:  # it holds the files' sha256s
        tmp.write_text(json.dumps(dict(sorted(entries.items())), indent=1, sort_keys=True) + "\n")


def shelved(folder_name: str, shelf: Path | None = None) -> Path | None:
    """The shelved file of cache folder `folder_name`, or None if there is none or it does not
    match its manifest entry (a damaged file is reported, never used)."""
    shelf = shelf or WEIGHTS
    entry = manifest(shelf).get(f"{folder_name}.pt")
    path = Path(shelf) / f"{folder_name}.pt"
    if entry is None or not path.exists():
        return None
    if digest(path)["sha256"] != entry["sha256"]:
        warnings.warn(f"shipped weights {path} do not match {Path(shelf) / 'manifest.json'}; ignoring them")
        return None
    return path


def shelve(model_path: Path, shelf: Path | None = None, *, command: str, checks: dict | None = None,
           hardware: str | None = None, note: str = "") -> Path:
    """Put a cache `model.pt` on `shelf` as `<its folder name>.pt` (EMA in float16, every 10th
    loss kept) and record it in the manifest, replacing other lengths of the same training;
    returns the shelved path."""
    shelf = shelf or WEIGHTS
    model_path = Path(model_path)
    state = torch.load(model_path, weights_only=True)
    small = {**state, "ema": {k: v.half() if v.is_floating_point() else v for k, v in state["ema"].items()},
             "losses": list(state["losses"])[9::10], "losses_every": 10}
    name = f"{model_path.parent.name}.pt"
    with verified_file(Path(shelf) / name, record=False) as tmp:  # the manifest holds its sha256
        torch.save(small, tmp)
    config = state["config"]
    entries = {k: e for k, e in manifest(shelf).items()  # a shelf keeps one length of a training
               if k == name or length_free(e["identity"]) != length_free(config)}
    for old in set(manifest(shelf)) - set(entries):
        Path(shelf, old).unlink(missing_ok=True)
    entries[name] = {"kind": config.get("kind"), "maze": config.get("maze"), "identity": config,
                     "steps": config["train"]["steps"], "command": command, "checks": checks or {},
                     "hardware": hardware or machine(),
                     "note": note, **digest(Path(shelf) / name)}
    _write_manifest(shelf, entries)
    return Path(shelf) / name


def float32(ema: dict) -> dict:
    """EMA weights with every floating-point tensor in float32 (the shelves hold them in 16 bits)."""
    return {k: v.float() if v.is_floating_point() else v for k, v in ema.items()}


def restore(folder: Path, shelf: Path | None = None) -> bool:
    """Write the shelved weights of cache `folder` as `folder/model.pt` (float32); False if
    `shelf` (default: the shipped weights) has none for it."""
    path = shelved(Path(folder).name, shelf)
    if path is None:
        return False
    state = torch.load(path, weights_only=True)
    state["ema"] = float32(state["ema"])
    state["shipped"] = str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)
    with verified_file(Path(folder) / "model.pt") as tmp:
        torch.save(state, tmp)
    return True


def length_free(identity: dict) -> str:
    """The config key of `identity` with every training length removed: two models equal
    under it are the same training stopped at different steps. A run that ends in a cool-down
    keeps its length (its rate schedule depends on it): cool-downs of other lengths, or from
    another start, are other trainings."""
    return config_hash(identity if as_data(identity).get("train", {}).get("cooldown") else without_steps(identity))


def warm_start(identity: dict, shelf: Path | None = None) -> Path | None:
    """The shelved file on `shelf` (default: the trainings under way) of the longest training
    that starts the run `identity` describes (`train.starts`: otherwise equal, no longer, and
    before its cool-down), or None: a run longer than one session goes on from it."""
    shelf = shelf or TRAINING_STATE
    best, best_steps, steps = None, -1, identity["train"]["steps"]
    for name, entry in manifest(shelf).items():
        if not starts(entry["identity"], entry["steps"], identity, steps):
            continue
        if best_steps < entry["steps"] and shelved(name[:-3], shelf) is not None:
            best, best_steps = Path(shelf) / name, entry["steps"]
    return best


def warm_weights(identity: dict) -> tuple[Path, tuple[dict, int]] | None:
    """(file, (float32 EMA weights, step)) of the longest shelved training that starts the run
    `identity` describes, looked for on the trainings under way and then on the shipped
    weights (so a cool-down or a longer run goes on from the shipped model), or None."""
    for shelf in (TRAINING_STATE, WEIGHTS):
        path = warm_start(identity, shelf)
        if path is not None:
            kept = torch.load(path, weights_only=True)
            return path, (float32(kept["ema"]), kept["config"]["train"]["steps"])
    return None


def continuation(folder: Path, config, seed: int, meta: dict, identity: dict):
    """How a training into cache `folder` goes on: (extend, warm file, warm weights). `extend`
    is a shorter cached run of the same kind (`train.shorter_run`); only when there is none and
    the run does not resume its own checkpoint, the shelved or shipped weights it warm-starts
    from (`warm_weights`, unless `enabled()` is off)."""
    extend = shorter_run(sibling_runs(folder), config, seed, meta)
    if extend is not None or (folder / "train.pt").exists() or not enabled():
        return extend, None, None
    return (extend, *(warm_weights(identity) or (None, None)))


def ship_planners(profile_name: str, mazes: Sequence[str], *, workers: int, command: str,
                  note: str = "", kind: str = "planner") -> dict[str, dict]:
    """Train the profile's planners for `mazes` (Maze2d mazes or rooms) without shipped weights
    (missing cache entries only), check each (`maze_planning.plan_check`) and put it on the shipped shelf; returns
    {maze: its manifest entry}. The wall time of the whole build goes into each entry. `kind`
    "replanner": the closed loop's planners instead (`planner.replanning_profile`)."""
    from . import maze_planning as mp
    from .build import build, job_profile, planner_profile
    from .planner import ensure_planner, planner_folder
    from .profiles import get_profile

    os.environ["LTLDOG_SHIPPED"] = "0"  # inherited by the build's worker processes
    tic = time.perf_counter()
    built = build(profile_name, [f"{kind}:{m}" for m in mazes], workers=workers)
    minutes = (time.perf_counter() - tic) / 60
    out = {}
    for maze_name in mazes:
        # a room's own data, horizon and length; a replanner's goal knots
        profile = planner_profile(job_profile(get_profile(profile_name), maze_name), kind)
        planner = ensure_planner(profile, maze_name, progress=False)
        folder = planner_folder(profile, maze_name)[0]
        checks = {**mp.plan_check(planner, profile.evaluation.starts), "build_minutes": round(minutes, 1),
                  "trained_here": f"{kind}:{maze_name}" in built}
        provenance = {"command": command, "note": "" if checks["trained_here"] else note}
        study = manifest(TRAINING_STATE).get(f"{folder.name}.pt")
        if not checks["trained_here"] and study is not None:  # trained by a study, maybe over sessions
            provenance = {"command": study["command"], "hardware": study["hardware"],
                          "note": "trained by the planner-length study, resumed from benchmarks/state"}
            checks["training_minutes"] = study["checks"].get("training_minutes")
        path = shelve(folder / "model.pt", checks=checks, **provenance)
        out[maze_name] = {"file": path.name, **manifest()[path.name]}
    return out


def ship_policies(profile_name: str, tasks: Sequence[str], *, workers: int, command: str,
                  note: str = "") -> dict[str, dict]:
    """Train the profile's PushT policies for `tasks` ("h16", "h192") without shipped weights
    (missing cache entries only), score each on the profile's test starts and put it on the
    shipped shelf; returns {task: its manifest entry}."""
    from .build import build
    from .profiles import get_profile
    from .pusht_policy import cached_episodes, ensure_policy, policy_folder

    os.environ["LTLDOG_SHIPPED"] = "0"  # inherited by the build's worker processes
    tic = time.perf_counter()
    built = build(profile_name, [f"policy:{t}" for t in tasks], workers=workers)
    minutes = (time.perf_counter() - tic) / 60
    profile, out = get_profile(profile_name), {}
    for task in tasks:
        policy = ensure_policy(profile, task, progress=False)
        run = cached_episodes(policy, profile.evaluation.pusht_seeds())
        trained_here = f"policy:{task}" in built
        checks = {"score": round(float(run["score"].mean()), 3), "score_std": round(float(run["score"].std()), 3),
                  "success": round(100 * float(run["success"].mean()), 1), "starts": len(run["score"]),
                  "training_minutes": round(policy.identity["train"]["steps"] / policy.training["steps_per_second"] / 60, 1),
                  "build_minutes": round(minutes, 1), "trained_here": trained_here}
        path = shelve(policy_folder(profile, task)[0] / "model.pt", checks=checks, command=command,
                      note="" if trained_here else note)
        out[task] = {"file": path.name, **manifest()[path.name]}
    return out


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Train, check and ship the planners (or PushT policies) of a "
                                             "profile (ltldog/weights/).")
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--mazes", nargs="+", default=["umaze", "medium", "large"], help="Maze2d mazes or rooms")
    ap.add_argument("--policies", nargs="+", choices=["h16", "h192"], help="PushT policies instead of planners")
    ap.add_argument("--replanning", action="store_true", help="the closed loop's planners (replanner jobs) instead")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--note", default="", help="the manifest's note on models found trained in the cache")
    args = ap.parse_args(argv)
    if args.policies:
        command = f"make pusht-policies PROFILE={args.profile}"
        for task, entry in ship_policies(args.profile, args.policies, workers=args.workers, command=command,
                                         note=args.note).items():
            print(f"{task}: {entry['checks']} -> ltldog/weights/{entry['file']} ({entry['size'] / 1e6:.1f} MB)")
        return
    target = "replan-planners" if args.replanning else "room-planners" if set(args.mazes) <= set(ROOMS) else "planners"
    command = f"make {target} PROFILE={args.profile}"
    for maze_name, entry in ship_planners(args.profile, args.mazes, workers=args.workers, command=command,
                                          note=args.note, kind="replanner" if args.replanning else "planner").items():
        print(f"{maze_name}: {entry['checks']} -> ltldog/weights/{entry['file']} ({entry['size'] / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()


__all__ = ["TRAINING_STATE", "WEIGHTS", "enabled", "float32", "length_free", "manifest", "restore", "shelve", "ship_planners", "ship_policies", "shelved", "warm_start", "warm_weights", "continuation"]
