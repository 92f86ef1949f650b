"""User-facing errors: the CLI prints their message as one line and exits non-zero."""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")


class ApproachRLError(Exception):
    """An error the user can fix: the message says what was expected and what to do next."""

    exit_code = 1


class InputError(ApproachRLError):
    """A raw input file is malformed. The message names the file and the line or frame."""

    exit_code = 2


class ConfigError(ApproachRLError):
    """A config value or TOML file is invalid."""

    exit_code = 2


class MissingArtifactError(ApproachRLError):
    """An earlier stage's output is missing: the message names the command to run first."""

    exit_code = 3


def finite_number(where: str, name: str, text: str) -> float:
    """``text`` as a finite float, or an :class:`InputError` naming ``where`` (file:line) and
    the column."""
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{where}: expected a number for {name}, got {text!r}") from None
    if not math.isfinite(value):
        raise InputError(f"{where}: expected a finite number for {name}, got {text!r}")
    return value


def missing(path: object, command: str) -> MissingArtifactError:
    """The standard message for an artifact an earlier stage should have written."""
    return MissingArtifactError(f"{path} not found: run `approach-rl {command}` first")


@contextlib.contextmanager
def utf8(path: str | Path, error: type[ApproachRLError] = InputError) -> Iterator[None]:
    """Read ``path`` as text inside this block: a byte that is not UTF-8 (a CSV saved by Excel
    in Windows-1252, a UTF-16 export) becomes one line naming the file and its line."""
    try:
        yield
    except UnicodeDecodeError:
        data = Path(path).read_bytes()
        try:
            data.decode("utf-8")
        except UnicodeDecodeError as exc:
            line = data[: exc.start].count(b"\n") + 1
            hint = ' (Excel: "CSV UTF-8")' if str(path).lower().endswith(".csv") else ""
            raise error(f"{path}:{line}: expected UTF-8 text, got the byte 0x{data[exc.start]:02x}; "
                        f"save the file as UTF-8{hint}") from None
        raise  # not this file's bytes


def reads_text(fn: Callable[..., T]) -> Callable[..., T]:
    """:func:`utf8` around a reader whose first argument is the file it reads."""
    @functools.wraps(fn)
    def wrapper(path, *args, **kwargs):
        with utf8(path):
            return fn(path, *args, **kwargs)
    return wrapper
