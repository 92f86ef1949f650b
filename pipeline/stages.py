"""The stage contract and the lock file.

A :class:`Stage` declares, for the resolved settings, what it depends on and writes
(:class:`StageSpec`: config dict, input files, output files) and how to do the work. The lock
file records each stage's config hash and the content hashes of its inputs and outputs;
:func:`status` compares against it. Only :mod:`approach_rl.runner` calls :func:`status` and
:func:`record` around a stage's ``execute``, so skipping works the same for every stage.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib
import json
import os
import re
import shutil
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from approach_rl import atomic
from approach_rl.config import config_hash
from approach_rl.console import warn
from approach_rl.errors import ApproachRLError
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
    table: str = ""
    """The settings table ``config``'s top-level keys are fields of (``ar``), so status names a
    changed one as the config file does (``ar.batch_size``); "" where they are tables."""
    shown_as: dict[str, str] = field(default_factory=dict)
    """Top-level keys status names otherwise (P2's ``policy`` is ``[policy.p2]``). Both are
    display only: the hash is of ``config``."""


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


@dataclass(frozen=True)
class Deferred:
    """A stage's execute step, ``module.name(settings, paths, **kwargs)``, imported on its
    first call.

    Describing a stage (its spec, its place in the runner) must not load what doing it needs:
    torch alone takes 2-3 s to import, and ``--help``, ``status`` and a sweep's parent process
    only ever read specs.
    """

    module: str
    name: str = "execute"
    kwargs: tuple[tuple[str, Any], ...] = ()
    """Keyword arguments bound to the call, as items: a stage stays hashable."""

    def __call__(self, settings: Settings, paths: Paths) -> Any:
        fn = getattr(importlib.import_module(self.module), self.name)
        return fn(settings, paths, **dict(self.kwargs))


def deferred(module: str, name: str = "execute", **kwargs: Any) -> Deferred:
    return Deferred(module, name, tuple(sorted(kwargs.items())))


def resuming(stage: Stage) -> Stage:
    """``stage`` continuing an interrupted run from its checkpoints where its execute step
    takes ``resume`` (the train-policy stages); any other stage as it is: they keep no
    checkpoints, and what they finished the lock already skips."""
    ex = stage.execute
    if not (isinstance(ex, Deferred) and "resume" in dict(ex.kwargs)):
        return stage
    return replace(stage, execute=deferred(ex.module, ex.name, **{**dict(ex.kwargs), "resume": True}))


def execute_modules(stages: Iterable[Stage]) -> tuple[str, ...]:
    """The modules the stages' deferred execute steps live in, for a worker to import before
    its first task."""
    return tuple(dict.fromkeys(s.execute.module for s in stages if isinstance(s.execute, Deferred)))


@dataclass
class StageStatus:
    up_to_date: bool
    reason: str


def file_hash(path: Path) -> str:
    """blake2b of a file's bytes, or of a folder's sorted relative names and file hashes.

    Content hashes, not mtimes: a copied or touched but unchanged dataset is not stale.
    """
    path = Path(path)
    if _pinned and (trusted := _pinned.get(os.path.abspath(path))) is not None:
        return trusted
    if not path.is_dir():
        return _cached_file_hash(path, path.stat())
    files = _files_under(str(path))
    # a folder whose every file keeps its (name, inode, size, mtime) keeps its hash: one walk,
    # no per-file lookups (54,000 of them in the demo's raw folder)
    sig = hashlib.blake2b(digest_size=16)
    for rel, _, st in files:
        sig.update(f"{rel}\0{st.st_dev}:{st.st_ino}:{st.st_size}:{st.st_mtime_ns}\n".encode())
    key = sig.hexdigest()
    if key in _folder_memo:
        return _folder_memo[key]
    h = hashlib.blake2b(digest_size=16)
    for rel, full, st in files:
        h.update(rel.encode())
        h.update(b"\0")
        h.update(_cached_file_hash(full, st).encode())
    digest = h.hexdigest()
    if all(time.time_ns() - st.st_mtime_ns > _FRESH_NS for _, _, st in files):
        _folder_memo[key] = digest
    return digest


def _files_under(root: str) -> list[tuple[str, str, os.stat_result]]:
    """Every file below ``root`` as (relative name, path, stat), in ``sorted(Path.rglob)``'s
    order (by name components) and with its rules (symlinked folders are not entered, symlinked
    files are followed). os.scandir, not rglob: a demo raw folder holds 54,000 OpenPose frames,
    and a sweep checks it in every variant (rglob took 2.2 s a walk here, this 0.4 s)."""
    out = []
    todo = [("", root)]
    while todo:
        rel, folder = todo.pop()
        with os.scandir(folder) as entries:
            for e in entries:
                name = f"{rel}/{e.name}" if rel else e.name
                if e.is_dir() and not e.is_symlink():
                    todo.append((name, e.path))
                elif e.is_file():
                    out.append((name, e.path, e.stat()))
    out.sort(key=lambda t: t[0].split("/"))
    return out


# A stage hashes its inputs when it checks the lock and again when it records it, and a sweep
# checks the same inputs in every variant: a file whose (device, inode, size, mtime) has not
# changed is not read twice in one process. By inode, not name, because a sweep's variants
# hold hard links of one file under many names. Files modified in the last two seconds are not
# memoised: file-system timestamps are coarse (a few ms), so a quick same-size rewrite could
# otherwise keep its old hash.
_memo: dict[tuple[int, int, int, int], str] = {}
_folder_memo: dict[str, str] = {}
"""Folder hashes by the signature of their files' names and stats (:func:`file_hash`)."""
_FRESH_NS = 2_000_000_000


def folder_memo() -> dict[str, str]:
    """The folder hashes this process knows, for :func:`learn_folder_memo` in a later one (a
    sweep keeps them in its store, so the next sweep's parent does not read the raw folder's
    54,000 files again; its workers get pinned hashes instead, :func:`pinned`)."""
    return dict(_folder_memo)


def learn_folder_memo(known: dict[str, str]) -> None:
    """Trust folder hashes computed elsewhere on this machine: a key is the signature of every
    file's name, device, inode, size and mtime, so an entry only matches a folder whose files
    are all unchanged."""
    _folder_memo.update(known)


_pinned: dict[str, str] = {}
"""File and folder hashes trusted by path inside :func:`pinned`."""


@contextlib.contextmanager
def pinned(hashes: dict[str, str]) -> Iterator[None]:
    """Trust these file and folder hashes, by path, while the block runs, without reading.

    A sweep's parent hashes the shared raw data once and its variants run inside this: each
    would otherwise read the demo's 54,000 raw files again (3.5 s a variant in a fresh worker).
    A file changed meanwhile is still caught, one run later: the records then hold the old
    hash, and the next status sees the new one.
    """
    saved = dict(_pinned)
    _pinned.update({os.path.abspath(p): h for p, h in hashes.items()})
    try:
        yield
    finally:
        _pinned.clear()
        _pinned.update(saved)


def _cached_file_hash(path: Path | str, st: os.stat_result) -> str:
    key = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)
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


def remember_hash(path: Path, digest: str) -> None:
    """Tell the memo that ``path`` (a hard link of a file hashed elsewhere, e.g. by a sweep's
    store) holds ``digest``."""
    st = path.stat()
    _memo[(st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)] = digest


def key(path: Path) -> str:
    """How the lock names a file (and how status matches one stage's outputs to another's inputs)."""
    return os.path.normpath(str(path))


_warned: set[tuple[str, int]] = set()


def read_lock(paths: Paths) -> dict[str, Any]:
    """The lock file's records; one that cannot be parsed (truncated, not UTF-8, the wrong
    shape) is reported, once per version of it, and read as empty, so every stage re-runs."""
    try:
        raw = paths.lock.read_bytes()
    except FileNotFoundError:
        return {}
    try:
        doc = json.loads(raw.decode("utf-8"))
        shape = isinstance(doc, dict) and all(
            isinstance(e, dict) and all(isinstance(e.get(k, {}), dict) for k in ("inputs", "outputs"))
            for e in doc.values())
        why = None if shape else "expected a JSON object of stage records"
    except UnicodeDecodeError:
        why = "expected UTF-8 JSON"
    except json.JSONDecodeError as exc:
        why = f"expected JSON ({exc.msg} at line {exc.lineno})"
    if why is None:
        return doc
    if (str(paths.lock), hash(raw)) not in _warned:
        _warned.add((str(paths.lock), hash(raw)))
        warn(f"{paths.lock}: {why}; it is ignored and every stage re-runs")
    return {}


def status(name: str, spec: StageSpec, paths: Paths) -> StageStatus:
    """Whether stage ``name`` under ``spec`` is up to date against the lock, and if not, why."""
    entry = read_lock(paths).get(name)
    if entry is None:
        return StageStatus(False, "never run")
    if entry.get("config_hash") != config_hash(spec.config):
        what = config_changes(entry.get("config"), spec.config, table=spec.table, shown_as=spec.shown_as)
        return StageStatus(False, f"config changed: {what}" if what else "config changed")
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


def config_changes(old: Any, new: Any, most: int = 3, *, table: str = "",
                   shown_as: dict[str, str] | None = None) -> str:
    """What differs between a stage's recorded config and its config now, as ``key old -> new``
    (``key added (v)``, ``key removed``), the first ``most`` of them, so that status says which
    setting re-runs a stage; "" when the record holds no config to compare. ``table`` and
    ``shown_as`` name the keys as the settings do (:attr:`StageSpec.table`). A key added as null (a table edit's
    unset fields) is shown only when nothing else changed."""
    if not isinstance(old, dict):
        return ""
    shown_as = shown_as or {}

    def flat(d: Any, prefix: str = "") -> dict[str, Any]:
        if not isinstance(d, dict):
            return {prefix: d}
        out: dict[str, Any] = {}
        for k, v in d.items():
            out |= flat(v, f"{prefix}.{k}" if prefix else str(k))
        return out

    def show(v: Any) -> str:
        text = json.dumps(v, default=str)
        return text if len(text) <= 40 else text[:37] + "..."

    def name(k: str) -> str:
        top, dot, rest = k.partition(".")
        return shown_as.get(top, f"{table}.{top}" if table else top) + dot + rest

    a, b = flat(old), flat(json.loads(json.dumps(new, default=str)))  # as the lock stores it
    keys = [k for k in sorted(a.keys() | b.keys()) if a.get(k, _MISSING) != b.get(k, _MISSING)]
    if any(k in a or b[k] is not None for k in keys):
        keys = [k for k in keys if k in a or b[k] is not None]
    changes = [f"{name(k)} added ({show(b[k])})" if k not in a else f"{name(k)} removed" if k not in b
               else f"{name(k)} {show(a[k])} -> {show(b[k])}" for k in keys]
    more = f" and {len(changes) - most} more" if len(changes) > most else ""
    return ", ".join(changes[:most]) + more


_MISSING = object()


def wrote(name: str, path: Path, paths: Paths) -> bool:
    """Whether stage ``name``'s last recorded run wrote ``path`` as it is now."""
    recorded = read_lock(paths).get(name, {}).get("outputs", {}).get(key(path))
    return Path(path).exists() and recorded == file_hash(path)


def record(name: str, spec: StageSpec, paths: Paths) -> None:
    """Record a finished stage's config and input/output hashes in the lock file."""
    write_record(name, {
        "config_hash": config_hash(spec.config),
        "config": spec.config,
        "inputs": {key(p): file_hash(p) for p in spec.inputs if Path(p).exists()},
        "outputs": {key(p): file_hash(p) for p in spec.outputs},
    }, paths)


def write_record(name: str, entry: dict[str, Any], paths: Paths) -> None:
    """Put one stage's record into the lock file (read, update, replace; callers hold the
    folder lock). A sweep also writes records whose hashes it already knows."""
    lock = read_lock(paths)
    lock[name] = entry
    atomic.write_json(paths.lock, lock)


class FolderBusy(ApproachRLError):
    exit_code = 75  # EX_TEMPFAIL: the same command succeeds once the other one ends


WAIT = False
"""Whether a command waits for a folder another command holds (``approach-rl --wait``)
instead of stopping with :class:`FolderBusy`."""
_held: dict[str, int] = {}


@contextlib.contextmanager
def folder_lock(paths: Paths) -> Iterator[None]:
    """Hold the project folder (``paths.processed``) for this process's stages; re-entrant.

    flock, not a pid file: the kernel releases it when the holder dies, even by SIGKILL, so a
    killed run never leaves the folder locked. The first holder sweeps what killed runs left.
    """
    name = os.path.abspath(paths.processed / ".approach-rl.lock")
    if name in _held:
        _held[name] += 1
        try:
            yield
        finally:
            _held[name] -= 1
        return
    f, created = _locked(paths, name)
    with f:
        f.truncate(0)
        f.write(f"pid {os.getpid()} ({' '.join([os.path.basename(sys.argv[0]), *sys.argv[1:]])})\n")
        f.flush()
        _sweep(paths)
        _held[name] = 1
        try:
            yield
        finally:
            del _held[name]
            # a command that fails in a new folder (a typo, the wrong directory) takes the
            # folders it made away again, rather than leave data/processed/ with a lock in it;
            # unlinked while held, so a command waiting on the file sees it is gone (_locked)
            with contextlib.suppress(OSError):  # the folder went away: the stage's error stands
                if created and os.listdir(paths.processed) == [os.path.basename(name)]:
                    os.unlink(name)
                    for d in created:
                        with contextlib.suppress(OSError):  # not empty: another command's files
                            d.rmdir()


def _locked(paths: Paths, name: str):
    """The lock file ``name``, open and flock-ed by this process, and the folders this process
    created for it. A holder that created the folder may unlink the file (and remove the
    folders) when it ends; a command that waited for that file then holds a lock on nothing,
    so it checks that the file it locked is still the one at ``name``, and one that meets the
    folder gone between its mkdir and its open starts again."""
    while True:
        created = [d for d in (paths.processed, *paths.processed.parents) if not d.exists()]
        try:
            paths.processed.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise atomic.io_error(exc, name) from None
        try:
            f = atomic.open_append(name)
        except ApproachRLError:
            if not paths.processed.is_dir():  # a holder removed the folder it had created
                continue
            raise
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            who = _holder(f)
            if not WAIT:
                f.close()
                raise FolderBusy(f"{paths.processed} is busy: {who} is using it; run again when "
                                 "it ends, or wait for it with `approach-rl --wait ...`") from None
            warn(f"{paths.processed} is busy: waiting for {who} to end")
            fcntl.flock(f, fcntl.LOCK_EX)
        try:
            here, mine = os.stat(name), os.fstat(f.fileno())
            same = (here.st_dev, here.st_ino) == (mine.st_dev, mine.st_ino)
        except FileNotFoundError:
            same = False
        if same:
            return f, created
        f.close()


def _holder(f) -> str:
    """The holder's line ("pid N (command)"). It writes it just after taking the lock, so a
    command started at the same moment can find the file still empty: wait up to 0.5 s for the
    line rather than name nobody."""
    for _ in range(50):
        f.seek(0)
        if who := f.read().strip():
            return who
        time.sleep(0.01)
    return "another approach-rl command"


_SYNTH_SCRATCH = re.compile(r"\.synth-[a-z0-9_]{8}")  # synth's mkdtemp in the raw folder


def _sweep(paths: Paths) -> None:
    """Remove this tool's temporary files and folders that a killed run left: only our own
    names, and in the raw folder (the user's) only at its top, where synth and atomic write."""
    for p in paths.raw.glob(".*"):
        if _SYNTH_SCRATCH.fullmatch(p.name) and p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
    for p in [*paths.raw.glob(".*.tmp"), *(q for d in (paths.processed, paths.models, paths.reports)
                                           for q in d.rglob(".*.tmp"))]:
        if atomic.TEMP_NAME.fullmatch(p.name) and p.is_file():
            p.unlink(missing_ok=True)
