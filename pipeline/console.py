"""One rich console for the whole tool, and progress bars that respect -q/--quiet."""

from __future__ import annotations

import logging

from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

# no emoji codes: "manifest.csv:100: expected ..." must not print as "manifest.csv💯 expected"
console = Console(emoji=False)
err_console = Console(stderr=True, emoji=False)

_verbosity = 0  # -1 quiet, 0 normal, >=1 verbose

log = logging.getLogger("approach_rl")


def set_verbosity(level: int) -> None:
    """-1: only errors; 0: normal; 1+: debug logging."""
    global _verbosity
    _verbosity = level
    console.quiet = level < 0
    logging.basicConfig(format="%(levelname)s %(name)s: %(message)s")
    log.setLevel(logging.DEBUG if level > 0 else logging.WARNING if level < 0 else logging.INFO)


def info(message: str) -> None:
    """A normal progress message (hidden by -q)."""
    console.print(message)


def warn(message: str) -> None:
    """A warning: shown unless -q, always on stderr so piping stdout stays clean."""
    if _verbosity >= 0:
        err_console.print(f"[yellow]warning:[/yellow] {escape(message)}", highlight=False, soft_wrap=True)


class _Progress(Progress):
    """A bar that goes away when its work fails: the error is then the one line left (in a
    log, a half-done bar was printed just before it)."""

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            return super().__exit__(exc_type, exc, tb)
        if not self.disable:  # Progress.stop would also end a log's line with a blank one
            self.live.transient = True
            self.live.stop()


def progress(transient: bool = False) -> Progress:
    """A progress bar (description, bar, n/N, elapsed, remaining, extra fields).

    Disabled under -q. Use ``task = p.add_task("label", total=N, status="")`` and
    ``p.update(task, advance=1, status="val acc 0.93")``.
    """
    return _Progress(
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        TextColumn("{task.fields[status]}"),
        console=console,
        transient=transient,
        disable=_verbosity < 0,
    )
