"""The typer app: global options, and each subcommand registered from its own module."""

from __future__ import annotations

import sys
from typing import Annotated, Any

import typer
from rich.markup import escape
from typer.core import TyperCommand, TyperGroup

try:  # typer 0.2x carries its own click
    from typer._click.exceptions import ClickException
except ImportError:  # pragma: no cover - older typer, with click beside it
    from click.exceptions import ClickException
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
from approach_rl.console import err_console, set_verbosity


class _FlagsTakeNoValue:
    """On/off and counted options take no value: no ``<bool>`` (or ``<int>`` for ``-v``) beside
    them in --help, which reads as if ``--quick true`` were the syntax. For every command's
    options, ours and typer's own (--help, -h, the completion ones), in one place."""

    def get_params(self, ctx: Any) -> list[Any]:
        params = super().get_params(ctx)  # type: ignore[misc]
        for p in params:
            if (getattr(p, "is_flag", False) or getattr(p, "count", False)) and p.metavar is None:
                p.metavar = ""
        return params


class _Command(_FlagsTakeNoValue, TyperCommand):
    pass


class _OneLineErrors(_FlagsTakeNoValue, TyperGroup):
    """A usage error (an unknown option, a missing argument, a value of the wrong type) in one
    line, as every other error this tool prints, instead of typer's usage line, hint and
    boxed panel: a script's log or a sweep's output keeps it on one line too."""

    def main(self, *args: Any, standalone_mode: bool = True, **kwargs: Any) -> Any:
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            # not standalone: typer returns an Exit's code, and raises click's errors to here
            code = super().main(*args, standalone_mode=False, **kwargs)
        except ClickException as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # typer printed the help already
                sys.exit(exc.exit_code)
            ctx = getattr(exc, "ctx", None)
            argv = kwargs.get("args") or (args[0] if args else None) or sys.argv[1:]
            # an option missing its value is raised without a context: name the command typed
            typed = next((a for a in argv if a in self.commands), None)
            path = ctx.command_path if ctx is not None else f"approach-rl {typed}" if typed else "approach-rl"
            where = f" (see `{path} --help`)"
            if getattr(exc, "option_name", None) in GLOBAL_OPTIONS and ctx is not None and ctx.parent is not None:
                where = (f" ({exc.option_name} is an option of approach-rl itself: put it before the "
                         f"command, `approach-rl {exc.option_name} {ctx.info_name} ...`)")
            err_console.print(f"[bold red]error:[/bold red] {escape(exc.format_message().rstrip('.'))}{escape(where)}",
                              highlight=False, soft_wrap=True)
            sys.exit(exc.exit_code)
        except typer.Abort:
            err_console.print("aborted", highlight=False)
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)


GLOBAL_OPTIONS = ("-v", "--verbose", "-q", "--quiet", "--wait", "--version")
"""The options of ``approach-rl`` itself (``_main``): given after a command, they are unknown there."""

app = typer.Typer(
    name="approach-rl",
    cls=_OneLineErrors,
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
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit."),
    ] = None,
    verbose: Annotated[int, typer.Option("--verbose", "-v", count=True, help="More output (repeatable).")] = 0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Only errors.")] = False,
    wait: Annotated[bool, typer.Option("--wait", help="When another command is using the "
                                       "project folder, wait for it instead of stopping.")] = False,
) -> None:
    set_verbosity(-1 if quiet else verbose)
    stages.WAIT = wait


for _name, _mod in COMMANDS:
    app.command(_name, cls=_Command, **_mod.COMMAND_KWARGS)(_mod.command)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
