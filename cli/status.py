"""`approach-rl status`: each stage, whether it is up to date, and what would re-run and why."""

from __future__ import annotations

import inspect
import shlex
from pathlib import Path
from typing import Annotated

from approach_rl import runner, settings
from approach_rl.cli import derive_ranges, evaluate, ingest, run, synth, train_ar, train_policy
from approach_rl.cli._common import (
    DEFAULT_PATHS,
    ConfigOpt,
    ModelsDir,
    ProcessedDir,
    RawDir,
    ReportsDir,
    flag,
    friendly_errors,
    make_paths,
)
from approach_rl.console import console
from rich.markup import escape
from rich.table import Table

COMMAND_KWARGS = {"epilog": "Runs nothing; `approach-rl run` then re-runs exactly the stages listed."}


@friendly_errors
def command(
    config: ConfigOpt = None,
    quick: Annotated[bool, flag("--quick", help="As `run --quick` would see it.")] = False,
    raw_dir: RawDir = DEFAULT_PATHS.raw,
    processed_dir: ProcessedDir = DEFAULT_PATHS.processed,
    models_dir: ModelsDir = DEFAULT_PATHS.models,
    reports_dir: ReportsDir = DEFAULT_PATHS.reports,
) -> None:
    """List the stages, whether each is up to date, and what would re-run and why. Runs nothing.

    Example: `approach-rl status` after editing approach-rl.toml.
    """
    rows = runner.status(settings.load(config, quick=quick),
                         paths=make_paths(raw_dir, processed_dir, models_dir, reports_dir))
    table = Table(title="approach-rl status", title_justify="left")
    for col in ("stage", "state", "why", "command"):
        table.add_column(col, overflow="fold")  # a setting's or a path's name cut short says nothing
    # the command that runs the stage under these settings and on these folders: quick
    # settings only `run --quick` has
    given = {"raw_dir": raw_dir, "processed_dir": processed_dir, "models_dir": models_dir,
             "reports_dir": reports_dir}
    for r in rows:
        state = ("[dim]skipped[/]" if r.skipped else "[green]up to date[/]" if r.up_to_date
                 else "[yellow]would run[/]")
        name = "run" if quick else r.stage.name
        cmd = f"approach-rl {name}{' --quick' if quick else ''}{_options(name, config, given)}"
        table.add_row(r.stage.name, state, escape(r.reason), escape(cmd))
    console.print(table)
    stale = [r.stage.name for r in rows if not r.up_to_date and not r.skipped]
    console.print(f"would run: {', '.join(stale)}" if stale else "everything is up to date")


COMMANDS = {"run": run, "synth": synth, "ingest": ingest, "train-ar": train_ar,
            "derive-ranges": derive_ranges, "train-policy": train_policy, "evaluate": evaluate}
FLAGS = {"raw_dir": "--raw-dir", "processed_dir": "--processed-dir", "models_dir": "--models-dir",
         "reports_dir": "--reports-dir", "out": "--out"}


def _options(command_name: str, config: Path | None, given: dict[str, Path]) -> str:
    """``-c`` and the folder options of this status call that the stage's command takes (synth
    writes the raw folder as ``--out``), so the command shown acts on the folders shown."""
    params = inspect.signature(COMMANDS[command_name.split()[0]].command).parameters
    defaults = {"raw_dir": DEFAULT_PATHS.raw, "processed_dir": DEFAULT_PATHS.processed,
                "models_dir": DEFAULT_PATHS.models, "reports_dir": DEFAULT_PATHS.reports}
    values = {**given, "out": given["raw_dir"]}
    defaults["out"] = defaults["raw_dir"]
    parts = [f" -c {shlex.quote(str(config))}"] if config else []
    parts += [f" {FLAGS[k]} {shlex.quote(str(v))}" for k, v in values.items() if k in params and Path(v) != defaults[k]]
    return "".join(parts)
