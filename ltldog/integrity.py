"""Integrity records: every artifact carries its size and SHA-256, checked on every read.

Every artifact is written through `verified_file(X)`: the data goes to a temporary sibling;
a file's record `X.check.json` ({"size", "sha256"}) is written atomically, a folder's (a
Minari dataset) `checksums.json` holds one record per file; then the data is renamed onto `X`. Writers and readers of one
artifact hold its build lock (`artifacts.build_lock`), so a reader never sees a record and
data from two different writes.

`verify(X)` raises `DamagedArtifact` (path, what is wrong, the command that rebuilds it) when
the record is missing (an interrupted or pre-record write) or disagrees with the file.
`usable(X, rebuild)` is the builders' form: True for a sound file, False for a missing one;
a damaged one is reported, moved aside under `<artifacts>/damaged/`, and False returned so
that the caller builds it again.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import uuid
import warnings
from pathlib import Path
from typing import Iterator

from .paths import artifacts

RECORD_SUFFIX = ".check.json"
FOLDER_RECORD = "checksums.json"


class DamagedArtifact(RuntimeError):
    """A cached artifact whose bytes are not the ones recorded when it was written."""

    def __init__(self, path: Path, problem: str, rebuild: str | None = None) -> None:
        self.path, self.problem, self.rebuild = Path(path), problem, rebuild
        how = f"; rebuild it with: {rebuild}" if rebuild else ""
        super().__init__(f"damaged artifact {path}: {problem}{how}")


def record_path(path: Path) -> Path:
    """Where the integrity record of file `path` lives."""
    return path.with_name(path.name + RECORD_SUFFIX)


def digest(path: Path) -> dict:
    """{"size": bytes, "sha256": hex} of file `path`."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return {"size": path.stat().st_size, "sha256": h.hexdigest()}


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    try:
        tmp.write_text(json.dumps(data, indent=1))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def verified_file(final: Path, *, record: bool = True) -> Iterator[Path]:
    """The one atomic writer: yield a temporary sibling of `final` to write, as a file or as a
    folder; on success record it (a file: `final.check.json`; a folder: its `checksums.json`;
    `record=False`: a file whose integrity is kept elsewhere, or none is wanted), then rename
    it onto `final`. On failure nothing is left behind."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.name}.tmp-{uuid.uuid4().hex[:8]}")
    try:
        yield tmp
        if tmp.is_dir():
            record_folder(tmp)
        elif record:
            _write_json(record_path(final), digest(tmp))
        os.replace(tmp, final)
    finally:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)


def _compare(path: Path, recorded: dict, rebuild: str | None) -> None:
    if not path.is_file():
        raise DamagedArtifact(path, "the file is missing", rebuild)
    size = path.stat().st_size
    if size != recorded.get("size"):
        raise DamagedArtifact(path, f"{size} bytes, {recorded.get('size')} recorded (truncated or overwritten)",
                              rebuild)
    if digest(path)["sha256"] != recorded.get("sha256"):
        raise DamagedArtifact(path, "its SHA-256 differs from the one recorded (corrupted)", rebuild)


def _read_record(path: Path, rebuild: str | None) -> dict:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise DamagedArtifact(path.parent if path.name == FOLDER_RECORD else path.with_name(
            path.name[: -len(RECORD_SUFFIX)]), "it has no integrity record (an interrupted write, "
            "or one by an older ltldog)", rebuild) from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise DamagedArtifact(path, "its integrity record is unreadable", rebuild) from None


def verify(path: Path, rebuild: str | None = None) -> None:
    """Raise `DamagedArtifact` unless file `path` matches its record."""
    path = Path(path)
    _compare(path, _read_record(record_path(path), rebuild), rebuild)


def record_folder(folder: Path) -> None:
    """Write `folder/checksums.json`: the record of every file below `folder`."""
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.name != FOLDER_RECORD)
    _write_json(folder / FOLDER_RECORD, {str(p.relative_to(folder)): digest(p) for p in files})


def verify_folder(folder: Path, rebuild: str | None = None) -> None:
    """Raise `DamagedArtifact` unless every file recorded in `folder/checksums.json` matches."""
    folder = Path(folder)
    for name, recorded in _read_record(folder / FOLDER_RECORD, rebuild).items():
        _compare(folder / name, recorded, rebuild)


def quarantine(path: Path) -> Path:
    """Move a damaged file (with its record) or folder under `<artifacts>/damaged/` (one
    outside the artifact folder: beside itself, renamed `*.damaged-<id>`); returns where it went."""
    path = Path(path).absolute()
    tag = uuid.uuid4().hex[:6]
    root = artifacts().absolute()
    if root in path.parents:
        target = root / "damaged" / f"{path.parent.name}-{path.name}-{tag}"
    else:
        target = path.with_name(f"{path.name}.damaged-{tag}")
    target.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        shutil.move(str(path), target)
    record = record_path(path)
    if record.exists():
        shutil.move(str(record), target.with_name(target.name + RECORD_SUFFIX))
    return target


def sound(path: Path, *, folder: bool = False) -> bool:
    """True if artifact `path` exists and matches its record (nothing is moved)."""
    try:
        (verify_folder if folder else verify)(Path(path))
        return True
    except DamagedArtifact:
        return False


def usable(path: Path, rebuild: str | None = None, *, folder: bool = False,
           then: str = "rebuilding it") -> bool:
    """True if artifact `path` exists and matches its record; False if it is missing. A damaged
    one is reported (a warning naming it, where it was moved and the rebuild command), moved
    aside, and False returned, so that the caller rebuilds it."""
    path = Path(path)
    if not path.exists():
        record_path(path).unlink(missing_ok=True)  # a record whose write never completed
        return False
    try:
        (verify_folder if folder else verify)(path, rebuild)
        return True
    except DamagedArtifact as error:
        discard(path, error, then=then)
        return False


def discard(path: Path, error: DamagedArtifact, *, then: str = "rebuilding it") -> Path:
    """Report `error` (a `DamagedArtifactWarning` naming the damage, its rebuild command and
    where the artifact went) and move artifact `path` (a file or a folder) aside; returns where
    it went."""
    moved = quarantine(path)
    warnings.warn(f"{error}; moved to {moved}, {then}", DamagedArtifactWarning, stacklevel=3)
    return moved


class DamagedArtifactWarning(UserWarning):
    """A damaged artifact was moved aside and is being rebuilt."""
