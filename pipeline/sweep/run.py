"""A sweep from start to end: resolve and write every variant's config, make the shared raw
data once, run the variants on an executor, write the summary."""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from approach_rl import atomic, config, executors, ingest, runner, settings, stages, synth
from approach_rl.console import info, progress, warn
from approach_rl.errors import ConfigError
from approach_rl.paths import Paths

from . import summary
from .grid import NAME, SEED_KEYS, Variant, tables
from .store import Store
from .variant import CONFIG, LOG, variant_paths

STORE = "_store"
FOLDER_HASHES = "folder-hashes.json"
"""The store's memo of folder hashes (the raw data's), by the signature of every file's name and
stats (``stages.file_hash``): the next sweep does not read the demo's 54,000 raw files again to
learn that they are unchanged."""


def _read_memo(path: Path) -> dict[str, str]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}  # none yet, or unreadable: every folder is hashed again, nothing is lost
    ok = isinstance(data, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in data.items())
    return data if ok else {}


@dataclass
class SweepResult:
    name: str
    folder: Path
    results: dict[str, dict[str, Any]]
    """variant id -> what run_variant returned"""
    seconds: float
    summary_files: list[Path] = field(default_factory=list)

    @property
    def failed(self) -> list[str]:
        return [k for k, r in self.results.items() if r.get("error")]


def resolve(v: Variant, config_file: Path | None, quick: bool) -> settings.Settings:
    """The variant's settings: the file <- --quick <- its overrides, then its seed k added to
    each policy seed (the configured value + k, so seed 0 is the configured run)."""
    # each variant reads its settings back from its approach-rl.toml: refused here, before any runs
    settings.check_file_grid_address(v.overrides.get("ar.grid_address"), f"sweep variant {v.id}")
    origin = f"sweep variant {v.id} (its [grid], [[cases]] or --set values)"
    cfg = settings.load(config_file, quick=quick, origin=origin, **tables(v.overrides))
    seeded = {k: _get(cfg, k) + v.seed for k in SEED_KEYS}
    return settings.load(config_file, quick=quick, origin=origin, **tables({**v.overrides, **seeded}))


def _get(cfg: Any, key: str) -> Any:
    for part in key.split("."):
        cfg = getattr(cfg, part)
    return cfg


def prepare(name: str, variants: list[Variant], root: Path, config_file: Path | None,
            quick: bool) -> list[tuple[Variant, Path, settings.Settings]]:
    """Every variant's folder with its resolved config (checked before anything runs: a bad
    value is one error up front, not N failed variants)."""
    resolved = [(v, resolve(v, config_file, quick)) for v in variants]  # all before any folder
    seen: dict[str, str] = {}
    for v, cfg in resolved:  # -1 and -1.0 name two folders but one run
        if (same := seen.setdefault(config.config_hash(cfg), v.id)) != v.id:
            raise ConfigError(f"variants {same} and {v.id} resolve to the same settings: give each value once")
    out = []
    for v, cfg in resolved:
        vdir = Path(os.path.abspath(root / name / v.id))
        if vdir.parent != Path(os.path.abspath(root / name)):  # a variant id is one folder name
            raise ConfigError(f"sweep variant {v.id!r}: expected a folder name inside {root / name}")
        vdir.mkdir(parents=True, exist_ok=True)
        text = config.template(cfg)
        if not (vdir / CONFIG).exists() or (vdir / CONFIG).read_text(encoding="utf-8") != text:
            atomic.write_text(vdir / CONFIG, text)
        atomic.write_json(vdir / "variant.json", {"id": v.id, "overrides": v.overrides, "seed": v.seed})
        out.append((v, vdir, cfg))
    return out


def shared_raw(cfg: settings.Settings, raw_dir: Path, root: Path) -> tuple[Path, dict | None]:
    """The raw folder every variant reads: the user's own data where ``raw_dir`` holds it, else
    the demo data synth writes once per ``[synth]`` config into the store (and its lock record,
    which each variant copies so its own lock says synth is up to date)."""
    if synth.STAGE.left_out(Paths(raw=raw_dir)):
        return Path(os.path.abspath(raw_dir)), None
    base = Path(os.path.abspath(root / STORE / f"synth-{config.config_hash(cfg.synth)}"))
    paths = Paths(raw=base / "raw", processed=base / "processed", models=base / "models",
                  reports=base / "reports")
    runner.run_stage(synth.STAGE, cfg, paths=paths)
    return paths.raw, stages.read_lock(paths)["synth"]


def _shared_inputs(cfg: settings.Settings, paths: Paths) -> dict[str, str]:
    """The hashes of what every variant's ingest reads from the shared raw folder (the manifest
    and each recording), computed once here: the workers trust them (``stages.pinned``) instead
    of each reading the demo's 54,000 files again."""
    spec = ingest.STAGE.spec(cfg, paths)
    return {str(p): stages.file_hash(p) for p in spec.inputs if Path(p).exists()}


def run_sweep(name: str, variants: list[Variant], executor: Any, *, root: Path = Path("runs"),
              config_file: Path | None = None, quick: bool = False, until: str | None = None,
              raw_dir: Path = Paths().raw, swept: list[str] | None = None) -> SweepResult:
    t0 = time.perf_counter()
    check_names(name, until, root)
    # the file the variants' settings come from, hashed as they read it (./approach-rl.toml
    # with no -c: the summary called that "the defaults")
    used = config.config_path(config_file)
    base = {"config_file": str(used) if used else None,
            "config_sha256": atomic.sha256(used) if used and used.is_file() else None,
            "quick": quick, "until": until}
    planned = prepare(name, variants, root, config_file, quick)
    synth_keys = sorted({k for v in variants for k in v.overrides if k.startswith("synth.")})
    if synth_keys and synth.STAGE.left_out(Paths(raw=raw_dir)):
        warn(f"sweep {name}: {', '.join(synth_keys)} swept, but {raw_dir} holds your own recordings: "
             "synth does not run, so every variant reads the same data (move them aside, or give "
             "--raw-dir an empty folder, to sweep the demo's)")
    if (seed_keys := sorted({k for v in variants for k in v.overrides if k in SEED_KEYS})) and \
            any(v.seed for v in variants):
        warn(f"sweep {name}: {', '.join(seed_keys)} swept with several sweep seeds: a sweep seed k "
             "is added to the configured one, so two grid points can train one seed (0 with k = 1 "
             "is 1 with k = 0); the summary's column shows the swept value, not the sum. Sweep "
             "the seeds with --seeds alone")
    raws: dict[str, tuple[Path, dict | None]] = {}
    store = Path(os.path.abspath(root / STORE))
    Store(store).root.mkdir(parents=True, exist_ok=True)
    memo = store / FOLDER_HASHES
    stages.learn_folder_memo(_read_memo(memo))
    todo, pins, pinned_for = [], {}, set()
    for v, vdir, cfg in planned:
        h = config.config_hash(cfg.synth)
        if h not in raws:
            raws[h] = shared_raw(cfg, raw_dir, root)
        raw, record = raws[h]
        todo.append((v.id, (str(vdir), str(raw), str(store), until, record)))
        reads = (h, config.config_hash(cfg.ingest))  # what ingest reads depends on both
        if reads not in pinned_for:
            pinned_for.add(reads)
            pins |= _shared_inputs(cfg, variant_paths(vdir, raw))
    # the memo keeps the folders' hashes for the next sweep; each raw folder is one entry per
    # recording (240 in the demo), and a few raw folders are swept at a time
    atomic.write_json(memo, dict(list(stages.folder_memo().items())[-4096:]))
    todo = [(vid, (*args, pins)) for vid, args in todo]
    info(f"sweep {name!r}: {len(todo)} variant(s) in {root / name}, {getattr(executor, 'slots', 1)} at a time")
    results = _drive(executor, todo)
    folder = root / name
    res = SweepResult(name, folder, results, time.perf_counter() - t0)
    for vid, r in results.items():
        if r.get("error"):
            warn(f"variant {vid} failed: {r['error']} (log: {folder / vid / LOG})")
    res.summary_files = summary.write(name, planned, results, swept or [], reports_root(root), base=base)
    atomic.write_json(folder / "sweep.json", {"name": name, "seconds": res.seconds, "results": results})
    return res


def check_names(name: str, until: str | None, root: Path) -> None:
    """``--until`` and the sweep's name, which is a folder under runs/ and reports/sweep/: a
    spec from someone else must not name a way out of them."""
    settings.check_until(until, [s.name for s in runner.STAGES])
    if not NAME.fullmatch(name):
        raise ConfigError(f"sweep name: expected letters, digits, '.', '_' and '-', starting with a letter "
                          f"or digit (it names a folder under {root}), got {name!r}")


def check(name: str, variants: list[Variant], root: Path, config_file: Path | None, quick: bool,
          until: str | None, raw_dir: Path = Paths().raw) -> None:
    """What would stop :func:`run_sweep` before its first variant, checked before any worker
    process starts (a local pool's workers import torch: an error would wait for them): the
    names, every variant's settings, and the demo's folds as ``approach-rl run`` checks them."""
    check_names(name, until, root)
    for v in variants:
        runner.check_up_front(resolve(v, config_file, quick), Paths(raw=raw_dir), until)


def reports_root(root: Path) -> Path:
    """reports/sweep/ beside a folder named ``runs`` (``runs`` -> ``reports/sweep``), else inside
    the storage folder: two ``--storage`` folders side by side, or one at ``/scratch``, must not
    share (or write to ``/reports``) one summary."""
    root = Path(root)
    return (root.parent if root.name == "runs" else root) / "reports" / "sweep"


def _drive(executor: Any, todo: list[tuple[str, tuple]]) -> dict[str, dict[str, Any]]:
    """Every variant on the executor, one progress bar naming the running ones."""
    results: dict[str, dict[str, Any]] = {}
    ids = [vid for vid, _ in todo]
    with progress() as bar:
        task = bar.add_task("sweep", total=len(todo), status="")
        show = lambda running: bar.update(task, status="running " + ", ".join(running))  # noqa: E731
        for i, r in executors.run_all(executor, [args for _, args in todo], ids, show):
            results[ids[i]] = {**r, "id": ids[i]}
            bar.update(task, advance=1)
    return results


__all__ = ["SweepResult", "check", "prepare", "resolve", "run_sweep", "variant_paths"]
