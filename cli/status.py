"""`approach-rl status`: each stage, whether it is up to date, and what would re-run and why."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Annotated, Any

import typer
from approach_rl import runner, settings
from approach_rl.cli._common import (
    DEFAULT_PATHS,
    ConfigOpt,
    ModelsDir,
    ProcessedDir,
    RawDir,
    ReportsDir,
    friendly_errors,
    make_paths,
)
from approach_rl.console import console
from rich.markup import escape
from rich.table import Table

COMMAND_KWARGS = {"epilog": "Runs nothing; `approach-rl run` then re-runs exactly the stages listed."}


@friendly_errors
def command(
    ctx: typer.Context,
    config: ConfigOpt = None,
    quick: Annotated[bool, typer.Option("--quick", help="As `run --quick` would see it.")] = False,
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
        target = ctx.find_root().command.commands[name.split()[0]]  # type: ignore[attr-defined]
        cmd = f"approach-rl {name}{' --quick' if quick else ''}{_options(target, config, given)}"
        table.add_row(r.stage.name, state, escape(r.reason), escape(cmd))
    console.print(table)
    stale = [r.stage.name for r in rows if not r.up_to_date and not r.skipped]
    console.print(f"would run: {', '.join(stale)}" if stale else "everything is up to date")



def _options(command: Any, config: Path | None, given: dict[str, Path]) -> str:
    """``-c`` and the folder options of this status call that the stage's ``command`` (a click
    command) takes, quoted for a shell, so the command shown acts on the folders shown (synth
    writes the raw folder as ``--out``)."""
    flags = {p.name: next(o for o in p.opts if o.startswith("--")) for p in command.params
             if any(o.startswith("--") for o in p.opts)}
    defaults = {"raw_dir": DEFAULT_PATHS.raw, "processed_dir": DEFAULT_PATHS.processed,
                "models_dir": DEFAULT_PATHS.models, "reports_dir": DEFAULT_PATHS.reports}
    values = {**given, "out": given["raw_dir"]}
    defaults["out"] = defaults["raw_dir"]
    parts = [f" -c {shlex.quote(str(config))}"] if config else []
    parts += [f" {flags[k]} {shlex.quote(str(v))}" for k, v in values.items() if k in flags and Path(v) != defaults[k]]
    return "".join(parts)
