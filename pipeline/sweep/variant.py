"""One variant, in whatever process the executor gives it: its stages in its own folder, each
one linked from the store when another variant already computed it, else run and published."""

from __future__ import annotations

import contextlib
import os
import time
import traceback
from pathlib import Path
from typing import Any

from approach_rl import atomic, console, runner, settings, stages
from approach_rl.errors import ApproachRLError
from approach_rl.paths import Paths

from .store import Store, changed, snapshot, stage_key

CONFIG = "approach-rl.toml"
"""The variant's resolved config (every key), beside its folders: ``approach-rl run -c`` it
there to reproduce the variant alone."""
RESULT = "sweep-result.json"
LOG = "sweep.log"


def variant_paths(vdir: Path, raw: Path) -> Paths:
    vdir = Path(os.path.abspath(vdir))
    return Paths(raw=raw, processed=vdir / "data" / "processed", models=vdir / "models",
                 reports=vdir / "reports")


def run_variant(vdir: str, raw: str, store_root: str, until: str | None, synth_record: dict | None,
                shared_hashes: dict[str, str] | None = None, threads: int = 0) -> dict[str, Any]:
    """Every stage of the variant in ``vdir`` (up to ``until``); never raises: a failure is
    reported in the result (``error``), so one variant does not stop the others. ``shared_hashes``:
    what the sweep hashed of the shared raw folder, by path (``stages.pinned``)."""
    t0 = time.perf_counter()
    vdir_p = Path(os.path.abspath(vdir))
    out: dict[str, Any] = {"id": vdir_p.name, "ran": [], "linked": [], "up_to_date": [],
                           "stage_seconds": 0.0, "wait_seconds": 0.0, "stage_times": {}, "error": None}
    (vdir_p / RESULT).unlink(missing_ok=True)  # written again only when this run finishes
    # a variant folder still held by a killed sweep's worker (finishing its stage): wait for it
    stages.WAIT = True
    if threads:
        import torch  # here, not at import: the parent of a pool need not load it

        torch.set_num_threads(threads)
    try:
        log_file = atomic.open_append(vdir_p / LOG)
    except ApproachRLError as exc:  # a link planted at the log: this variant's failure, said so
        out["error"] = f"{type(exc).__name__}: {exc}"
        log_file = None
    if log_file is not None:
        with log_file as log, _console_to(log), stages.pinned(shared_hashes or {}):
            try:
                _stages(vdir_p, Path(raw), Store(Path(store_root)), until, synth_record, out)
            except Exception as exc:  # noqa: BLE001 - any failure is this variant's, reported
                log.write(traceback.format_exc())
                out["error"] = f"{type(exc).__name__}: {exc}"
    out["seconds"] = time.perf_counter() - t0
    # start, config, hashing, linking: what the sweep adds to the stages' own work
    out["overhead_seconds"] = out["seconds"] - out["stage_seconds"] - out["wait_seconds"]
    if out["error"] is None:
        atomic.write_json(vdir_p / RESULT, out)
    return out


@contextlib.contextmanager
def _console_to(log: Any):
    """A variant's stage output goes to its sweep.log, not between the sweep's progress bar."""
    # rich's `file` getter answers sys.stdout when none was set; restoring that would pin this
    # moment's stdout (a test runner's capture) for good, so the unset value itself is kept
    consoles = (console.console, console.err_console)
    saved = [c._file for c in consoles]
    for c in consoles:
        c.file = log
    try:
        yield
    finally:
        for c, f in zip(consoles, saved, strict=True):
            c._file = f


def _stages(vdir: Path, raw: Path, store: Store, until: str | None, synth_record: dict | None,
            out: dict[str, Any]) -> None:
    cfg = settings.load(vdir / CONFIG)
    paths = variant_paths(vdir, raw)
    with stages.folder_lock(paths):
        if synth_record is not None:  # the sweep wrote the shared raw folder: say so in our lock
            stages.write_record("synth", synth_record, paths)
        for stage in runner.STAGES:
            if stage.name != "synth":
                _stage(stage, cfg, paths, vdir, store, out)
            if stage.name == until:
                break


def _stage(stage: stages.Stage, cfg: settings.Settings, paths: Paths, vdir: Path, store: Store,
           out: dict[str, Any]) -> None:
    spec = stage.spec(cfg, paths)
    if stages.status(stage.name, spec, paths).up_to_date:
        out["up_to_date"].append(stage.name)
        return
    key, inputs = stage_key(stage.name, spec, vdir)
    if not store.has(key):
        t = time.perf_counter()
        with store.lock(key):
            out["wait_seconds"] += time.perf_counter() - t  # another variant computing it
            if not store.has(key):
                before = snapshot(paths)
                t = time.perf_counter()
                runner.run_stage(stage, cfg, paths=paths, force=True)
                out["stage_seconds"] += time.perf_counter() - t
                out["stage_times"][stage.name] = round(time.perf_counter() - t, 3)
                record = stages.read_lock(paths)[stage.name]
                store.publish(key, vdir, changed(before, snapshot(paths)), record)
                out["ran"].append(stage.name)
                return
    record = store.link_into(key, vdir)
    stages.write_record(stage.name, {**record, "inputs": inputs}, paths)
    out["linked"].append(stage.name)
