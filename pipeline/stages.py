"""Stage caching: each stage declares its config, inputs and outputs; a lock file records
their hashes, and an unchanged stage is skipped with a one-line message (weasel-style).

Usage inside a stage's ``run``::

    spec = StageSpec("ingest", config=to_dict(cfg), inputs=[...], outputs=[...])
    if not force and up_to_date(spec, paths):
        return ...  # prints "ingest: up to date (nothing changed)"
    ... do the work, writing outputs atomically ...
    record(spec, paths)
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from approach_rl import atomic
from approach_rl.config import config_hash
from approach_rl.console import info
from approach_rl.paths import Paths

_CHUNK = 1 << 20


@dataclass
class StageSpec:
    """What a stage depends on and produces."""

    name: str
    config: dict[str, Any]
    inputs: list[Path] = field(default_factory=list)
    outputs: list[Path] = field(default_factory=list)


@dataclass
class StageStatus:
    name: str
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


def _key(path: Path) -> str:
    return os.path.normpath(str(path))


def read_lock(paths: Paths) -> dict[str, Any]:
    try:
        return json.loads(paths.lock.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


def status(spec: StageSpec, paths: Paths) -> StageStatus:
    """Whether ``spec`` is up to date against the lock, and if not, why."""
    entry = read_lock(paths).get(spec.name)
    if entry is None:
        return StageStatus(spec.name, False, "never run")
    if entry.get("config_hash") != config_hash(spec.config):
        return StageStatus(spec.name, False, "config changed")
    for out in spec.outputs:
        if not Path(out).exists():
            return StageStatus(spec.name, False, f"output {out} missing")
        if entry.get("outputs", {}).get(_key(out)) != file_hash(out):
            return StageStatus(spec.name, False, f"output {out} changed since it was written")
    recorded = entry.get("inputs", {})
    if set(recorded) != {_key(p) for p in spec.inputs}:
        return StageStatus(spec.name, False, "inputs changed")
    for inp in spec.inputs:
        if not Path(inp).exists():
            return StageStatus(spec.name, False, f"input {inp} missing")
        if recorded.get(_key(inp)) != file_hash(inp):
            return StageStatus(spec.name, False, f"input {inp} changed")
    return StageStatus(spec.name, True, "nothing changed")


def up_to_date(spec: StageSpec, paths: Paths, *, force: bool = False) -> bool:
    """True (and says so) when the stage can be skipped."""
    if force:
        return False
    st = status(spec, paths)
    if st.up_to_date:
        info(f"{spec.name}: up to date (nothing changed)")
    return st.up_to_date


def record(spec: StageSpec, paths: Paths) -> None:
    """Record a finished stage's config and input/output hashes in the lock file."""
    lock = read_lock(paths)
    lock[spec.name] = {
        "config_hash": config_hash(spec.config),
        "config": spec.config,
        "inputs": {_key(p): file_hash(p) for p in spec.inputs if Path(p).exists()},
        "outputs": {_key(p): file_hash(p) for p in spec.outputs},
    }
    atomic.write_json(paths.lock, lock)
