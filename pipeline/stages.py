"""The stage contract and the lock file.

A :class:`Stage` declares, for the resolved settings, what it depends on and writes
(:class:`StageSpec`: config dict, input files, output files) and how to do the work. The lock
file records each stage's config hash and the content hashes of its inputs and outputs;
:func:`status` compares against it. Only :mod:`approach_rl.runner` calls :func:`status` and
:func:`record` around a stage's ``execute``, so skipping works the same for every stage.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from approach_rl import atomic
from approach_rl.config import config_hash
from approach_rl.paths import Paths

if TYPE_CHECKING:  # for annotations only: settings imports every stage package, which import this
    from approach_rl.settings import Settings

_CHUNK = 1 << 20


@dataclass
class StageSpec:
    """What a stage depends on and produces."""

    config: dict[str, Any]
    """The settings it reads (a changed value re-runs it); only those, so others do not."""
    inputs: list[Path] = field(default_factory=list)
    outputs: list[Path] = field(default_factory=list)


def _runs(paths: Paths) -> str | None:
    return None


@dataclass(frozen=True)
class Stage:
    """One step of the pipeline, as the runner drives it."""

    name: str
    """Its lock entry and its subcommand: ``ingest``, ``train-policy p1``, ..."""
    spec: Callable[[Settings, Paths], StageSpec]
    """What it reads and writes under these settings; reads no file beyond its inputs."""
    execute: Callable[[Settings, Paths], Any]
    """Does the work, every output written atomically; called only when the stage is stale or
    forced. What it returns is the stage's result for Python callers."""
    left_out: Callable[[Paths], str | None] = _runs
    """Why ``approach-rl run`` leaves the stage out this time (``None``: it runs). Only synth
    has one: it never writes over a user's own data."""


@dataclass
class StageStatus:
    up_to_date: bool
    reason: str


def file_hash(path: Path) -> str:
    """blake2b of a file's bytes, or of a folder's sorted relative names and file hashes.

    Content hashes, not mtimes: a copied or touched but unchanged dataset is not stale.
    """
    path = Path(path)
    if not path.is_dir():
        return _cached_file_hash(path)
    h = hashlib.blake2b(digest_size=16)
    for sub in sorted(p for p in path.rglob("*") if p.is_file()):
        h.update(str(sub.relative_to(path)).encode())
        h.update(b"\0")
        h.update(_cached_file_hash(sub).encode())
    return h.hexdigest()


# A stage hashes its inputs when it checks the lock and again when it records it; within one
# process a file whose size and mtime have not changed is not read twice. Files modified in the
# last two seconds are not memoised: file-system timestamps are coarse (a few ms), so a quick
# same-size rewrite could otherwise keep its old hash.
_memo: dict[tuple[str, int, int, int], str] = {}
_FRESH_NS = 2_000_000_000


def _cached_file_hash(path: Path) -> str:
    st = path.stat()
    key = (os.path.abspath(path), st.st_ino, st.st_size, st.st_mtime_ns)
    if key in _memo:
        return _memo[key]
    h = hashlib.blake2b(digest_size=16)
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    digest = h.hexdigest()
    if time.time_ns() - st.st_mtime_ns > _FRESH_NS:
        _memo[key] = digest
    return digest


def key(path: Path) -> str:
    """How the lock names a file (and how status matches one stage's outputs to another's inputs)."""
    return os.path.normpath(str(path))


def read_lock(paths: Paths) -> dict[str, Any]:
    try:
        return json.loads(paths.lock.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


def status(name: str, spec: StageSpec, paths: Paths) -> StageStatus:
    """Whether stage ``name`` under ``spec`` is up to date against the lock, and if not, why."""
    entry = read_lock(paths).get(name)
    if entry is None:
        return StageStatus(False, "never run")
    if entry.get("config_hash") != config_hash(spec.config):
        return StageStatus(False, "config changed")
    for out in spec.outputs:
        if not Path(out).exists():
            return StageStatus(False, f"output {out} missing")
        if entry.get("outputs", {}).get(key(out)) != file_hash(out):
            return StageStatus(False, f"output {out} changed since it was written")
    recorded = entry.get("inputs", {})
    if set(recorded) != {key(p) for p in spec.inputs}:
        return StageStatus(False, "inputs changed")
    for inp in spec.inputs:
        if not Path(inp).exists():
            return StageStatus(False, f"input {inp} missing")
        if recorded.get(key(inp)) != file_hash(inp):
            return StageStatus(False, f"input {inp} changed")
    return StageStatus(True, "nothing changed")


def wrote(name: str, path: Path, paths: Paths) -> bool:
    """Whether stage ``name``'s last recorded run wrote ``path`` as it is now."""
    recorded = read_lock(paths).get(name, {}).get("outputs", {}).get(key(path))
    return Path(path).exists() and recorded == file_hash(path)


def record(name: str, spec: StageSpec, paths: Paths) -> None:
    """Record a finished stage's config and input/output hashes in the lock file."""
    lock = read_lock(paths)
    lock[name] = {
        "config_hash": config_hash(spec.config),
        "config": spec.config,
        "inputs": {key(p): file_hash(p) for p in spec.inputs if Path(p).exists()},
        "outputs": {key(p): file_hash(p) for p in spec.outputs},
    }
    atomic.write_json(paths.lock, lock)
