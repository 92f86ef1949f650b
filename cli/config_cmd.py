"""`approach-rl config`: write (or print) a commented approach-rl.toml with every default."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer
from approach_rl import config
from approach_rl.cli._common import friendly_errors
from approach_rl.console import info
from approach_rl.errors import ConfigError
from approach_rl.settings import Settings

COMMAND_KWARGS = {"epilog": "Every stage reads its own table; unknown keys are errors."}


@friendly_errors
def command(
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Where to write the file (default: "
                                              "approach-rl.toml).", show_default=False)] = None,
    show: Annotated[bool, typer.Option("--show", help="Print it instead of writing it.")] = False,
    force: Annotated[bool, typer.Option("--force", "-f", help="Overwrite an existing file.")] = False,
) -> None:
    """Write approach-rl.toml: every stage's settings at their defaults, each with its meaning.

    Example: `approach-rl config` then edit `[sim]`'s `r2_form` and `approach-rl run` re-trains
    only P2 and what follows; `approach-rl config --show | less` to read it.
    """
    text = config.template(Settings())
    if show and out is not None:
        raise ConfigError("config: --show prints the file and --out writes it: give one of them")
    out = out if out is not None else Path("approach-rl.toml")
    if show:
        typer.echo(text, nl=False)  # plain: rich would wrap long comment lines
        return
    config.write_template(out, text, force=force)
    info(f"wrote {out} ({len(dataclasses.fields(Settings))} tables)")
