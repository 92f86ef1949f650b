"""The paper's published numbers, shipped as data (pipeline/data/paper_results.json)."""

from __future__ import annotations

import functools
import json
from importlib import resources
from typing import Any


@functools.cache
def _load_text() -> str:
    return resources.files("approach_rl.data").joinpath("paper_results.json").read_text("utf-8")


def load() -> dict[str, Any]:
    """The whole file: ``citation``, ``table3``, ``table4``, ``text``, ``fig4`` (a fresh copy)."""
    return json.loads(_load_text())


def table_rows(table: str) -> dict[str, dict[str, Any]]:
    """``{row label: {column: value}}`` of ``table3`` or ``table4``."""
    return load()[table]["rows"]


def citation() -> str:
    return load()["citation"]
