"""The content-addressed stage store that lets variants share the stages they have in common.

A stage's key is its name, its config hash and the content hashes of its inputs (named relative
to the variant folder): exactly what the lock file compares, so two variants with equal keys
would compute the same files. The first variant to need a key runs the stage in its own folder
and publishes every file the stage wrote into ``<root>/_store/<key>/`` as hard links; the others
hard-link those files into their folders and copy the lock record, so their runner sees the
stage up to date. Nothing is copied: a variant's multi-MB datasets are the store's inodes.

Every pipeline write is atomic (temp file + rename), so a stage re-run in one variant replaces
its link with a new file and never writes through into the store or another variant.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from approach_rl import atomic, stages
from approach_rl.config import config_hash
from approach_rl.errors import InputError
from approach_rl.paths import Paths

LOCK_FILES = {"approach-rl.lock.json", ".approach-rl.lock"}
"""The variant's own bookkeeping, never part of a stage's files."""

def _rel(path: Path, root: Path) -> str:
    """A file's name in a key: relative to the variant folder, else absolute (a shared raw
    folder has the same absolute name in every variant)."""
    p = Path(os.path.abspath(path))
    try:
        return str(p.relative_to(os.path.abspath(root)))
    except ValueError:
        return str(p)


def stage_key(name: str, spec: stages.StageSpec, root: Path) -> tuple[str, dict[str, str]]:
    """The store key of stage ``name`` under ``spec`` in variant folder ``root``, and the input
    hashes it was computed from (lock keys -> hash)."""
    hashes = {stages.key(p): stages.file_hash(p) for p in spec.inputs if Path(p).exists()}
    items = sorted((_rel(Path(k), root), h) for k, h in hashes.items())
    blob = json.dumps([name, config_hash(spec.config), items])
    digest = hashlib.blake2b(blob.encode(), digest_size=12).hexdigest()
    return f"{name.replace(' ', '-')}-{digest}", hashes


def snapshot(paths: Paths) -> dict[str, tuple[int, int, int]]:
    """Every file under the variant's processed, models and reports folders, by path."""
    out = {}
    for top in (paths.processed, paths.models, paths.reports):
        for dirpath, _, names in os.walk(top):
            for n in names:
                if n in LOCK_FILES or atomic.TEMP_NAME.fullmatch(n):
                    continue
                p = os.path.join(dirpath, n)
                st = os.stat(p)
                out[p] = (st.st_ino, st.st_size, st.st_mtime_ns)
    return out


def changed(before: dict[str, tuple[int, int, int]], after: dict[str, tuple[int, int, int]]) -> list[str]:
    return sorted(p for p, s in after.items() if before.get(p) != s)


def _link(src: Path, dst: Path) -> None:
    """Hard-link ``src`` at ``dst`` atomically (a killed link leaves only a temp name the
    folder lock sweeps); a copy where the two are on different file systems."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.parent / f".{dst.name}.{secrets.token_hex(4)}.tmp"
    try:
        os.link(src, tmp)
    except OSError as exc:
        if exc.errno not in (errno.EXDEV, errno.EPERM, errno.EMLINK):
            raise
        shutil.copy2(src, tmp)
    os.replace(tmp, dst)


class Store:
    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    def entry(self, key: str) -> Path:
        return self.root / key

    def has(self, key: str) -> bool:
        return (self.entry(key) / "entry.json").exists()

    @contextlib.contextmanager
    def lock(self, key: str) -> Iterator[None]:
        """One variant computes a key at a time; the others wait, then link (flock: released
        when the holder dies, even by SIGKILL)."""
        locks = self.root / ".locks"
        locks.mkdir(parents=True, exist_ok=True)
        with atomic.open_append(locks / f"{key}.lock") as f:
            fcntl.flock(f, fcntl.LOCK_EX)
            yield

    def publish(self, key: str, root: Path, files: list[str], record: dict[str, Any]) -> None:
        """Link the files a stage wrote in variant ``root`` into the store under ``key``, with
        its lock ``record`` (paths relative to ``root``); renamed into place whole."""
        tmp = self.root / f".tmp-{key}-{secrets.token_hex(4)}"
        rels = [_rel(Path(f), root) for f in files]
        for f, rel in zip(files, rels, strict=True):
            _link(Path(f), tmp / "files" / rel)
        entry = {"files": {rel: stages.file_hash(Path(f)) for f, rel in zip(files, rels, strict=True)},
                 "record": _relative(record, root)}
        atomic.write_json(tmp / "entry.json", entry)
        try:
            os.rename(tmp, self.entry(key))
        except OSError:  # published meanwhile by a process that did not hold the lock
            shutil.rmtree(tmp, ignore_errors=True)

    def link_into(self, key: str, root: Path) -> dict[str, Any]:
        """Hard-link entry ``key``'s files into variant ``root``; its lock record, with the
        variant's own file names."""
        path = self.entry(key) / "entry.json"
        try:
            entry = json.loads(path.read_text(encoding="utf-8"))
            files = dict(entry["files"])
        except (ValueError, KeyError, TypeError):
            raise InputError(f"{path}: expected a store entry written by approach-rl sweep; delete "
                             f"{self.entry(key)} and run the sweep again") from None
        # a store may be shared (a cluster's file system): its names must not lead out of the
        # variant folder, where the links would replace other files
        if bad := next((r for r in files if os.path.isabs(r) or ".." in Path(r).parts), None):
            raise InputError(f"{path}: expected file names inside the variant folder, got {bad!r}; "
                             f"delete {self.entry(key)} and run the sweep again")
        for rel, digest in files.items():
            dst = root / rel
            _link(self.entry(key) / "files" / rel, dst)
            stages.remember_hash(dst, digest)
        return _absolute(entry["record"], root)


def _relative(record: dict[str, Any], root: Path) -> dict[str, Any]:
    return {**record, "outputs": {_rel(Path(k), root): h for k, h in record.get("outputs", {}).items()}}


def _absolute(record: dict[str, Any], root: Path) -> dict[str, Any]:
    def back(rel: str) -> str:
        return rel if os.path.isabs(rel) else stages.key(root / rel)
    return {**record, "outputs": {back(k): h for k, h in record.get("outputs", {}).items()}}
