"""Options shared by every subcommand, and the error handler that keeps tracebacks away
from users."""

from __future__ import annotations

import functools
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from approach_rl.atomic import io_error
from approach_rl.console import err_console
from approach_rl.errors import ApproachRLError
from approach_rl.paths import Paths
from rich.markup import escape

F = TypeVar("F", bound=Callable[..., object])

ConfigOpt = Annotated[
    Path | None,
    typer.Option(
        "--config",
        "-c",
        help="TOML file overriding any stage setting (default: ./approach-rl.toml if present).",
        show_default=False,
    ),
]
RawDir = Annotated[Path, typer.Option("--raw-dir", help="Raw recordings and manifest.csv.")]
ProcessedDir = Annotated[
    Path, typer.Option("--processed-dir", help="Windowed datasets, caches, lock file.")
]
ModelsDir = Annotated[Path, typer.Option("--models-dir", help="Trained models.")]
ReportsDir = Annotated[Path, typer.Option("--reports-dir", help="Metrics, tables, figures.")]


ForceOpt = Annotated[
    bool, typer.Option("--force", "-f", help="Re-run even when inputs and config are unchanged.")
]
def seed_option(table: str, cfg: object, what: str) -> Any:
    """``--seed``, saying what it seeds and its default (``[table] seed`` of ``cfg``)."""
    return Annotated[int | None, typer.Option("--seed", help=f"Seed of {what}." + default(table, cfg, "seed"),
                                              show_default=False)]
DeviceOpt = Annotated[
    str | None,
    typer.Option("--device", help="auto, cpu or cuda (default auto: cuda when torch sees one, else cpu).", show_default=False),
]

DEFAULT_PATHS = Paths()


def default(table: str, cfg: object, key: str) -> str:
    """A flag's help suffix naming the setting it overrides and that setting's default, read
    from the config class itself, so help and defaults cannot disagree."""
    value = getattr(cfg, key)
    shown = ", ".join(map(str, value)) if isinstance(value, tuple) else str(value).lower() if isinstance(value, bool) else value
    return f" Overrides [{table}] {key} (default {shown})."


def make_paths(
    raw_dir: Path = DEFAULT_PATHS.raw,
    processed_dir: Path = DEFAULT_PATHS.processed,
    models_dir: Path = DEFAULT_PATHS.models,
    reports_dir: Path = DEFAULT_PATHS.reports,
) -> Paths:
    return Paths(raw=raw_dir, processed=processed_dir, models=models_dir, reports=reports_dir)


def _flag_given(fn: Callable[..., object], kwargs: dict[str, Any], value: Any) -> str | None:
    """``--flag value`` for the one option of ``fn`` that was given ``value`` (a setting's error
    names the flag typed, not the key it sets); None when none or several were."""
    hits = [k for k, v in kwargs.items()
            if v is not None and not isinstance(v, (bool, Path)) and type(v) is type(value) and v == value]
    if len(hits) != 1:
        return None
    meta = getattr(typing.get_type_hints(fn, include_extras=True).get(hits[0]), "__metadata__", ())
    # typer.Option("--name", ...) in Annotated keeps the first name as its ``default``
    decls = [d for m in meta for d in (getattr(m, "default", None), *(getattr(m, "param_decls", None) or ()))
             if isinstance(d, str) and d.startswith("--")]
    return f"{decls[0]} {value}" if decls else None


def friendly_errors(fn: F) -> F:
    """Turn :class:`ApproachRLError`, an OS error (a full disk, a read-only folder, ...) and
    running out of memory into a one-line message and a non-zero exit code."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (ApproachRLError, OSError) as exc:
            if isinstance(exc, OSError) and exc.errno is None:  # not the OS's: h5py reuses it
                raise
            err = exc if isinstance(exc, ApproachRLError) else io_error(exc)
            text = str(err)
            # only the flags layer's errors: a sweep variant's (origin "sweep variant ...") was
            # relabelled as whichever option happened to hold the same value
            if getattr(err, "origin", None) == "command line" and (named := _flag_given(fn, kwargs, err.value)):
                text = named + text[len(err.origin):]  # "--camera-stride 0: [ingest] ...", not "command line: ..."
            # escaped: messages name config tables such as [sim], which rich would eat as markup
            err_console.print(f"[bold red]error:[/bold red] {escape(text)}", highlight=False, soft_wrap=True)
            raise typer.Exit(code=err.exit_code) from None
        except MemoryError:
            # a size no check bounds (a huge [synth] minutes, a dataset beyond this machine)
            err_console.print("[bold red]error:[/bold red] out of memory: lower the sizes this run "
                              "reads or makes ([synth] minutes and participants, the recordings, "
                              "[policy] episodes_per_update) or use a machine with more", highlight=False,
                              soft_wrap=True)
            raise typer.Exit(code=1) from None
        except KeyboardInterrupt:
            err_console.print("interrupted: nothing half-written was kept")
            raise typer.Exit(code=130) from None

    return wrapper  # type: ignore[return-value]
