"""User-facing errors: the CLI prints their message as one line and exits non-zero."""

from __future__ import annotations

import math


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
