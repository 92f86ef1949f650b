"""`approach-rl status`: each stage, whether it is up to date, and what would re-run and why."""

from __future__ import annotations

from typing import Annotated

from approach_rl import runner, settings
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
    # the command that runs the stage under these settings: quick settings only `run --quick` has
    with_config = f" -c {config}" if config else ""
    for r in rows:
        state = ("[dim]skipped[/]" if r.skipped else "[green]up to date[/]" if r.up_to_date
                 else "[yellow]would run[/]")
        cmd = f"approach-rl run --quick{with_config}" if quick else f"approach-rl {r.stage.name}{with_config}"
        table.add_row(r.stage.name, state, escape(r.reason), escape(cmd))
    console.print(table)
    stale = [r.stage.name for r in rows if not r.up_to_date and not r.skipped]
    console.print(f"would run: {', '.join(stale)}" if stale else "everything is up to date")
