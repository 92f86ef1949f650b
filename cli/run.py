"""`approach-rl run`: the whole pipeline, each stage cached, and a summary against the paper."""

from __future__ import annotations

from typing import Annotated

import typer
from approach_rl import runner, settings
from approach_rl.cli._common import (
    DEFAULT_PATHS,
    ConfigOpt,
    ForceOpt,
    ModelsDir,
    ProcessedDir,
    RawDir,
    ReportsDir,
    friendly_errors,
    make_paths,
)

STAGE_NAMES = ", ".join(f'"{s.name}"' if " " in s.name else s.name for s in runner.STAGES)
STAGE_ORDER = " -> ".join(s.name for s in runner.STAGES)

COMMAND_KWARGS = {
    "epilog": "Stages: " + STAGE_ORDER
    + ". synth runs only without your own data/raw/manifest.csv."
}


@friendly_errors
def command(
    quick: Annotated[
        bool,
        typer.Option("--quick", help="Tiny data, few epochs and episodes, the same code paths "
                     "(under a minute on 2 cores; what CI runs)."),
    ] = False,
    until: Annotated[
        str | None,
        typer.Option("--until", help=f"Stop after this stage, one of {STAGE_NAMES} (quote a name with a space).",
                     show_default=False),
    ] = None,
    resume: Annotated[
        bool,
        typer.Option("--resume", help="Continue an interrupted train-policy stage from its last "
                     "checkpoint (stages that finished are skipped in any case)."),
    ] = False,
    allow_outside_raw: Annotated[
        bool, typer.Option("--allow-outside-raw", help="Read manifest recordings that resolve outside the raw folder.")
    ] = False,
    config: ConfigOpt = None,
    force: ForceOpt = False,
    raw_dir: RawDir = DEFAULT_PATHS.raw,
    processed_dir: ProcessedDir = DEFAULT_PATHS.processed,
    models_dir: ModelsDir = DEFAULT_PATHS.models,
    reports_dir: ReportsDir = DEFAULT_PATHS.reports,
) -> None:
    """Run every stage that is not up to date, then print what ran and the headline numbers
    next to the paper's. A second run does nothing and says so.

    Example: `approach-rl run` (the demo, 3-5 minutes on 2 cores), `approach-rl run --quick`.
    """
    runner.run(settings.load(config, quick=quick, ingest={"allow_outside_raw": allow_outside_raw or None}),
               paths=make_paths(raw_dir, processed_dir, models_dir, reports_dir), force=force,
               until=until, resume=resume)
