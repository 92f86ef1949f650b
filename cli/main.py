"""The typer app: global options, and each subcommand registered from its own module."""

from __future__ import annotations

from typing import Annotated

import typer
from approach_rl import __version__, stages
from approach_rl.cli import (
    config_cmd,
    derive_ranges,
    evaluate,
    export,
    ingest,
    run,
    status,
    sweep,
    synth,
    train_ar,
    train_policy,
)
from approach_rl.cli._common import flag
from approach_rl.console import set_verbosity

app = typer.Typer(
    name="approach-rl",
    help=(
        "Train a robot to approach a user doing a daily activity, close enough to monitor them "
        "without distracting them (Raggioli et al., Int J Soc Robot 2023).\n\n"
        "Stages, each cached: " + run.STAGE_ORDER + " (p2-other: "
        "P2 under the other reward form, for the report). `approach-rl run` does them all."
    ),
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode="markdown",
    context_settings={"help_option_names": ["-h", "--help"]},
)

# (command name, module): help and options live with each command.
COMMANDS = [
    ("run", run),
    ("synth", synth),
    ("ingest", ingest),
    ("train-ar", train_ar),
    ("derive-ranges", derive_ranges),
    ("train-policy", train_policy),
    ("evaluate", evaluate),
    ("export", export),
    ("status", status),
    ("sweep", sweep),
    ("config", config_cmd),
]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"approach-rl {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool | None,
        flag("--version", callback=_version, is_eager=True, help="Print the version and exit."),
    ] = None,
    verbose: Annotated[int, flag("--verbose", "-v", count=True, help="More output (repeatable).")] = 0,
    quiet: Annotated[bool, flag("--quiet", "-q", help="Only errors.")] = False,
    wait: Annotated[bool, flag("--wait", help="When another command is using the "
                                       "project folder, wait for it instead of stopping.")] = False,
) -> None:
    set_verbosity(-1 if quiet else verbose)
    stages.WAIT = wait


for _name, _mod in COMMANDS:
    app.command(_name, **_mod.COMMAND_KWARGS)(_mod.command)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
