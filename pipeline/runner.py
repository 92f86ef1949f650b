"""The whole pipeline: the stage registry, ``approach-rl run`` and ``approach-rl status``.

Each stage stays its own cached unit (``approach_rl.stages``); this module only knows their
order, where their config lives and what ``--quick`` shrinks. A stage runs when its own lock
entry says it must, so a second ``run`` does nothing and a changed ``[sim]`` value re-runs only
what depends on the simulation.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import inspect
import os
import tempfile
import time
import typing
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

from approach_rl import config, stages
from approach_rl.console import console, info
from approach_rl.errors import ApproachRLError, InputError, MissingArtifactError
from approach_rl.paths import Paths
from rich.markup import escape


@dataclass(frozen=True)
class Stage:
    """One step of the pipeline, as the registry knows it."""

    name: str
    """What `run` and `status` print: ``ingest``, ``train-policy p1``, ..."""
    command: str
    """The subcommand that runs it alone."""
    package: str
    """Where its ``run`` and ``spec`` live (the package, or its ``.stage`` module)."""
    table: str
    """Its table in approach-rl.toml."""
    config_cls: str
    """``module:Class`` of its config dataclass."""
    spec_kwargs: dict[str, Any] = field(default_factory=dict)
    """Extra keyword arguments of its ``spec`` (``which="p1"``)."""
    run_kwargs: dict[str, Any] = field(default_factory=dict)
    """Extra keyword arguments of its ``run`` (``which=("p1",)``)."""

    def module(self) -> ModuleType:
        mod = importlib.import_module(self.package)
        if hasattr(mod, "run") and hasattr(mod, "spec"):
            return mod
        return importlib.import_module(f"{self.package}.stage")

    def config_class(self) -> type:
        mod, _, cls = self.config_cls.partition(":")
        return getattr(importlib.import_module(mod), cls)

    def load_config(self, doc: Mapping[str, Any]) -> Any:
        return config.build(self.config_class(), config.section(doc, self.table), where=self.table)

    def spec(self, cfg: Any, paths: Paths, config_file: Path | None = None) -> stages.StageSpec:
        fn = self.module().spec
        extra = dict(self.spec_kwargs)
        # a stage whose spec also reads a neighbour's table (policy reads [sim]) gets the file
        if "config_file" in inspect.signature(fn).parameters:
            extra["config_file"] = config_file
        return fn(cfg, paths, **extra)

    def run(self, cfg: Any, *, paths: Paths, force: bool, config_file: Path | None) -> Any:
        return self.module().run(cfg, paths=paths, force=force, config_file=config_file,
                                 **self.run_kwargs)


STAGES: tuple[Stage, ...] = (
    Stage("synth", "synth", "approach_rl.synth", "synth", "approach_rl.synth.config:SynthConfig"),
    Stage("ingest", "ingest", "approach_rl.ingest", "ingest",
          "approach_rl.ingest.config:IngestConfig"),
    Stage("train-ar", "train-ar", "approach_rl.ar", "ar", "approach_rl.ar.config:ArConfig"),
    Stage("derive-ranges", "derive-ranges", "approach_rl.sim", "sim",
          "approach_rl.sim.config:SimConfig"),
    Stage("train-policy p1", "train-policy p1", "approach_rl.policy", "policy",
          "approach_rl.policy.config:PoliciesConfig", {"which": "p1"}, {"which": ("p1",)}),
    Stage("train-policy p2", "train-policy p2", "approach_rl.policy", "policy",
          "approach_rl.policy.config:PoliciesConfig", {"which": "p2"}, {"which": ("p2",)}),
    Stage("evaluate", "evaluate", "approach_rl.evaluate", "evaluate",
          "approach_rl.evaluate.config:EvaluateConfig"),
)
"""The pipeline in order. ``synth`` runs only for generated data (see :func:`wants_synth`)."""

QUICK: dict[str, dict[str, Any]] = {
    # 2 min at a 0.25 clip share: 30 s camera clips, so every clip yields 100-frame windows
    "synth": {"participants": 4, "minutes": 2.0, "camera_clip_fraction": 0.25},
    "ar": {"epochs_max": 2, "patience_epochs": 1, "folds": 2, "split_kinds": ["grouped"],
           "batch_size": 128},
    # small batches and a higher rate: 32 quick updates bring P1 near 100% success (measured over
    # seeds 0-1), so P2's hand-overs (P1 must succeed first) stay cheap to generate
    "policy": {
        "p1": {"episodes": 8192, "episodes_per_update": 256, "lr": 0.01,
               "epsilon_decay_episodes": 2048, "test_episodes": 1000, "stop_min_episodes": 0,
               "checkpoint_every_updates": 0},
        "p2": {"episodes": 8192, "episodes_per_update": 1024, "lr": 0.01,
               "epsilon_decay_episodes": 2048, "test_episodes": 1000, "stop_min_episodes": 0,
               "checkpoint_every_updates": 0},
    },
    "evaluate": {"episodes": 1000, "batch_episodes": 1000},
}
"""``run --quick``: tiny data, few epochs and episodes, the same code paths. Applied over the
user's TOML; keys a stage's config does not have are dropped, so a renamed field never breaks
the quick run (it only makes it slower)."""


# -- configuration ----------------------------------------------------------------------------


def _merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in top.items():
        out[k] = _merge(out.get(k, {}), v) if isinstance(v, Mapping) else v
    return out


def _known(cls: Any, values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` restricted to fields of dataclass ``cls`` (recursing into nested ones)."""
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        return dict(values)
    hints = typing.get_type_hints(cls)
    out: dict[str, Any] = {}
    for name, value in values.items():
        if name not in hints:
            continue
        out[name] = _known(hints[name], value) if isinstance(value, Mapping) else value
    return out


def quick_overrides() -> dict[str, Any]:
    """:data:`QUICK`, limited to the fields each stage's config really has."""
    out: dict[str, Any] = {}
    for stage in STAGES:
        if stage.table in QUICK and stage.table not in out:
            with contextlib.suppress(ImportError, AttributeError):
                out[stage.table] = _known(stage.config_class(), QUICK[stage.table])
    return out


def resolve_doc(config_file: Path | None, *, quick: bool = False) -> dict[str, Any]:
    """The user's TOML (``./approach-rl.toml`` by default), with the quick overrides on top."""
    doc = config.load_toml(config_file)
    return _merge(doc, quick_overrides()) if quick else doc


@contextlib.contextmanager
def _config_file_for(doc: dict[str, Any], config_file: Path | None, quick: bool) -> Iterator[Path | None]:
    """The file every stage reads its (and its neighbours') tables from."""
    if not quick:
        yield config_file
        return
    from approach_rl.evaluate.configfile import dumps

    with tempfile.TemporaryDirectory(prefix="approach-rl-quick-") as tmp:
        path = Path(tmp) / "approach-rl.toml"
        path.write_text(dumps(doc), encoding="utf-8")
        yield path


# -- what would run ---------------------------------------------------------------------------


def wants_synth(paths: Paths) -> bool:
    """Generate demo data when data/raw has no manifest, or when it holds data synth wrote
    (then a changed ``[synth]`` regenerates it). A user's own data is never overwritten."""
    return not paths.manifest.exists() or "synth" in stages.read_lock(paths)


@dataclass
class StageState:
    """One row of ``approach-rl status``."""

    stage: Stage
    up_to_date: bool
    reason: str
    skipped: bool = False


def status(*, paths: Paths = Paths(), config_file: Path | None = None,
           quick: bool = False) -> list[StageState]:
    """Every stage, whether it is up to date, and what would re-run and why (runs nothing)."""
    doc = resolve_doc(config_file, quick=quick)
    with _config_file_for(doc, config_file, quick) as stage_file:
        return _status(doc, paths, stage_file)


def _status(doc: dict[str, Any], paths: Paths, stage_file: Path | None) -> list[StageState]:
    out: list[StageState] = []
    stale_outputs: dict[str, str] = {}
    for stage in STAGES:
        if stage.name == "synth" and not wants_synth(paths):
            out.append(StageState(stage, True, f"skipped: {paths.manifest} is your own data",
                                  skipped=True))
            continue
        try:
            spec = stage.spec(stage.load_config(doc), paths, stage_file)
        except (ImportError, AttributeError) as exc:
            out.append(StageState(stage, False, f"not available in this build ({exc})"))
            continue
        except MissingArtifactError as exc:  # its inputs come from a stage that has not run
            out.append(StageState(stage, False, f"waits for an earlier stage: {exc}"))
            continue
        except InputError as exc:  # e.g. a malformed manifest: the stage would fail on it
            out.append(StageState(stage, False, f"would fail: {exc}"))
            continue
        st = stages.status(spec, paths)
        reason = st.reason
        upstream = sorted({stale_outputs[k] for k in map(_key, spec.inputs)
                           if k in stale_outputs})
        if upstream and st.up_to_date:
            reason = f"will re-run if {', '.join(upstream)} changes its outputs"
        out.append(StageState(stage, st.up_to_date and not upstream, reason))
        if not st.up_to_date or upstream:
            for o in spec.outputs:
                stale_outputs[_key(o)] = stage.name
    return out


def _key(path: Path) -> str:
    return os.path.normpath(str(path))


# -- run --------------------------------------------------------------------------------------


@dataclass
class StageOutcome:
    stage: str
    action: str
    """``ran``, ``up to date``, ``skipped`` or ``failed``."""
    reason: str
    seconds: float = 0.0


@dataclass
class RunResult:
    """What ``approach-rl run`` did, and evaluate's headline numbers."""

    outcomes: list[StageOutcome]
    headline: dict[str, Any] | None
    seconds: float

    @property
    def ran(self) -> list[str]:
        return [o.stage for o in self.outcomes if o.action == "ran"]


def run(
    *,
    paths: Paths = Paths(),
    force: bool = False,
    config_file: Path | None = None,
    quick: bool = False,
    until: str | None = None,
) -> RunResult:
    """Every stage in order, each skipped when up to date; ``force`` re-runs them all.

    ``until`` stops after the named stage (``train-ar``, ...).
    """
    doc = resolve_doc(config_file, quick=quick)
    names = [s.name for s in STAGES]
    if until is not None and until not in names:
        raise ApproachRLError(f"--until: expected one of {', '.join(names)}, got {until!r}")
    outcomes: list[StageOutcome] = []
    headline = None
    t_start = time.perf_counter()
    with _config_file_for(doc, config_file, quick) as stage_file:
        for stage in STAGES:
            if stage.name == "synth" and not wants_synth(paths):
                outcomes.append(StageOutcome(stage.name, "skipped",
                                             f"{paths.manifest} holds your own data"))
                continue
            cfg = stage.load_config(doc)
            console.rule(f"[bold]{stage.name}")
            t0 = time.perf_counter()
            try:
                st = stages.status(stage.spec(cfg, paths, stage_file), paths)
                result = stage.run(cfg, paths=paths, force=force, config_file=stage_file)
            except ApproachRLError as exc:
                outcomes.append(StageOutcome(stage.name, "failed", str(exc),
                                             time.perf_counter() - t0))
                _summary(outcomes, None, time.perf_counter() - t_start, paths)
                raise
            seconds = time.perf_counter() - t0
            if st.up_to_date and not force:
                outcomes.append(StageOutcome(stage.name, "up to date", "nothing changed", seconds))
            else:
                outcomes.append(StageOutcome(stage.name, "ran", "forced" if force else st.reason,
                                             seconds))
            if stage.name == "evaluate":
                headline = getattr(result, "headline", None)
            if stage.name == until:
                break
    res = RunResult(outcomes, headline, time.perf_counter() - t_start)
    _summary(res.outcomes, res.headline, res.seconds, paths)
    return res


def _summary(outcomes: list[StageOutcome], headline: dict[str, Any] | None, seconds: float,
             paths: Paths) -> None:
    from rich.table import Table

    table = Table(title="approach-rl run", title_justify="left")
    for col in ("stage", "what happened", "why", "seconds"):
        table.add_column(col, justify="right" if col == "seconds" else "left")
    style = {"ran": "green", "up to date": "dim", "skipped": "dim", "failed": "bold red"}
    for o in outcomes:
        table.add_row(o.stage, f"[{style[o.action]}]{o.action}[/]", escape(o.reason), f"{o.seconds:.1f}")
    console.print(table)
    if headline:
        h = Table(title="headline (ours vs the paper)", title_justify="left")
        for col in ("", "ours", "paper"):
            h.add_column(col, justify="left" if not col else "right")
        rows = [
            ("P1 success rate (%)", "p1_success_rate_pct", "paper_p1_success_rate_pct", 1),
            ("P1+P2 success rate (%)", "p1p2_success_rate_pct", "paper_p1p2_success_rate_pct", 1),
            ("P2 closer on success (m)", "p2_closer_m", "paper_p2_closer_m", 2),
            ("Impact (%)", "impact_pct", "paper_impact_pct", 1),
        ]
        for label, ours, ref, d in rows:
            h.add_row(label, _num(headline.get(ours), d), _num(headline.get(ref), 2))
        h.add_row("P2 share of random-to-oracle gap", _num(headline.get("p2_gap_closed"), 3), "")
        console.print(h)
    failed = [o.stage for o in outcomes if o.action == "failed"]
    if failed:
        info(f"Stopped at {failed[0]} after {seconds:.1f} s (the error follows).")
    elif outcomes and all(o.action in ("up to date", "skipped") for o in outcomes):
        info(f"Nothing to do: every stage is up to date ({seconds:.1f} s).")
    elif any(o.stage == "evaluate" for o in outcomes):
        info(f"Done in {seconds:.1f} s; the report is {paths.reports / 'report.md'}.")
    else:
        info(f"Done in {seconds:.1f} s (stopped before evaluate).")


def _num(v: Any, digits: int) -> str:
    if v is None or not isinstance(v, (int, float)) or v != v:
        return "n/a"
    return f"{v:.{digits}f}"


def config_tables() -> list[tuple[str, type]]:
    """``(table, config class)`` of every stage built in this install, in pipeline order."""
    out: list[tuple[str, type]] = []
    for stage in STAGES:
        if any(t == stage.table for t, _ in out):
            continue
        with contextlib.suppress(ImportError, AttributeError):
            out.append((stage.table, stage.config_class()))
    return out


def config_template() -> str:
    """The commented approach-rl.toml of ``approach-rl config``: every default, documented."""
    from approach_rl.evaluate.configfile import template

    return template(config_tables())
