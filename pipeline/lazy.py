"""Names a package exports without importing them until first use.

torch takes 2-3 s to import. ``approach-rl --help``, ``status``, ``config`` and a sweep's parent
process read settings and stage specs only, so the packages whose models need torch
(:mod:`approach_rl.ar`, :mod:`approach_rl.policy`, :mod:`approach_rl.evaluate`) hand out those
models on demand (PEP 562) instead of importing them with the package.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable
from typing import Any


def exports(package: str, where: dict[str, str], submodules: Iterable[str] = ()) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package``: ``where`` maps each name to the module that
    defines it; ``submodules`` are the package's own modules offered as attributes."""
    submodules = frozenset(submodules)

    def __getattr__(name: str) -> Any:
        if name in submodules:
            return importlib.import_module(f"{package}.{name}")
        if name in where:
            return getattr(importlib.import_module(where[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
