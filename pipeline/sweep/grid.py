"""What a sweep runs: the grid of overrides (``--set`` flags or a SPEC.toml) times the seeds.

A variant is one point of the cartesian product and one seed. Its id is a readable slug plus a
short content hash of its overrides and seed, so the same variant gets the same folder in every
sweep of that name, whatever order the keys were given in.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from approach_rl import config
from approach_rl.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SEED_KEYS = ("policy.p1.seed", "policy.p2.seed")
"""What a sweep seed varies: the policies' training seeds only. synth's, train-ar's and the test
episodes' seeds stay as configured, so every seed of a variant shares the data and the
recognizers (run once) and is tested on the same episodes: the spread over seeds is the
policies' own."""


STUDIES = ("paper-readings",)
"""Built-in SPECs, in approach_rl/data/studies/."""


def study_path(name: str) -> Path:
    if name not in STUDIES:
        raise ConfigError(f"--study: expected one of {', '.join(STUDIES)}, got {name!r}")
    return Path(__file__).resolve().parent.parent / "data" / "studies" / f"{name}.toml"


@dataclass(frozen=True)
class Variant:
    overrides: dict[str, Any]
    """Dotted key -> value (``{"sim.r2_form": "literal"}``), the swept keys only."""
    seed: int
    """The sweep seed k (0 .. seeds-1), added to each of :data:`SEED_KEYS`' configured value."""

    @property
    def id(self) -> str:
        blob = json.dumps({"overrides": self.overrides, "seed": self.seed}, sort_keys=True)
        digest = hashlib.blake2b(blob.encode(), digest_size=4).hexdigest()
        parts = [f"{k.rsplit('.', 1)[-1]}-{_slug(v)}" for k, v in sorted(self.overrides.items())]
        slug = "_".join([*parts, f"s{self.seed}"])[:60]
        return f"{slug}-{digest}"


def _slug(v: Any) -> str:
    text = json.dumps(v) if not isinstance(v, str) else v
    return re.sub(r"[^A-Za-z0-9.+-]+", "", text.replace(" ", "")) or "x"


def parse_value(text: str) -> Any:
    """A value as TOML reads it (``0`` int, ``-1.5`` float, ``true``, ``[0.5, 1.0]``), else the
    bare string (``literal``)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def split_top(text: str) -> list[str]:
    """Split ``a,b,[1, 2]`` at the commas outside brackets and quotes."""
    out, depth, quote, cur = [], 0, "", ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(cur)
            cur = ""
            continue
        cur += ch
    out.append(cur)
    return [s.strip() for s in out if s.strip()]


def parse_sets(sets: list[str]) -> dict[str, list[Any]]:
    """``["sim.r2_form=literal,product"]`` -> ``{"sim.r2_form": ["literal", "product"]}``."""
    grid: dict[str, list[Any]] = {}
    for s in sets:
        key, eq, values = s.partition("=")
        key = key.strip()
        parts = split_top(values) if eq else []
        table, _, field = key.rpartition(".")
        if not eq or not table or not field or not parts or not all(p.strip() for p in parts):
            raise ConfigError(f"--set {s!r}: expected TABLE.KEY=V1,V2,... with no empty value "
                              "(e.g. sim.r2_form=literal,product)")
        grid[key] = [parse_value(v) for v in parts]
    return grid


SPEC_KEYS: dict[str, tuple[type, str]] = {
    "name": (str, "a folder name (a string)"), "seeds": (int, "an integer >= 1"),
    "quick": (bool, "true or false"), "until": (str, "a stage name (a string)"),
    "config": (str, "a path to a TOML file (a string)"), "workers": (int, "an integer >= 0"),
    "executor": (str, '"local", "ray" or "inline"'),
}
"""The ``[sweep]`` table of a SPEC.toml: each key's type and how its error says it."""


def read_spec(path: Path) -> tuple[dict[str, Any], dict[str, list[Any]]]:
    """A SPEC.toml: ``[sweep]`` (name, seeds, quick, until, config), ``[grid]``
    (``"sim.r2_form" = ["literal", "product"]``; a scalar is a one-value axis) and any number of
    ``[[cases]]`` (each a set of keys that go together, ``"sim.r2_form" = "literal"`` with
    ``"sim.p2_failure_reward" = -10``; the variants are every case times the grid), returned
    as ``opts["cases"]``."""
    try:
        doc = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: sweep spec not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    extra = sorted(set(doc) - {"sweep", "grid", "cases"})
    if extra:
        raise ConfigError(f"{path}: unknown table(s) {', '.join(extra)}; expected [sweep], [grid] and [[cases]]")
    opts = dict(doc.get("sweep", {}))
    if bad := sorted(set(opts) - set(SPEC_KEYS)):
        raise ConfigError(f"{path}: [sweep] unknown key(s) {', '.join(bad)}; known: {', '.join(sorted(SPEC_KEYS))}")
    for key, (kind, what) in SPEC_KEYS.items():
        # bool("false") is True and int(2.7) is 2: a wrong type must not run another sweep
        if key in opts and (not isinstance(opts[key], kind) or isinstance(opts[key], bool) != (kind is bool)
                            or (kind is int and opts[key] < (1 if key == "seeds" else 0))):
            raise ConfigError(f"{path}: [sweep] {key} = {config.show(opts[key])}: expected {what}")
    grid = {k: (v if isinstance(v, list) else [v]) for k, v in doc.get("grid", {}).items()}
    for k, v in grid.items():
        if "." not in k or not v:
            raise ConfigError(f"{path}: [grid] {k!r}: expected \"TABLE.KEY\" = [values...]")
    cases = doc.get("cases", [])
    if not isinstance(cases, list) or not all(isinstance(c, dict) and c for c in cases):
        raise ConfigError(f"{path}: cases: expected [[cases]] tables of \"TABLE.KEY\" = value")
    for i, c in enumerate(cases, 1):
        if bad := [k for k in c if "." not in k or k in grid]:
            raise ConfigError(f"{path}: [[cases]] {i}: {', '.join(map(repr, bad))}: expected \"TABLE.KEY\" keys "
                              "not also in [grid]")
    if cases:
        opts["cases"] = cases
    return opts, grid


def variants(grid: dict[str, list[Any]], seeds: int, cases: list[dict[str, Any]] | None = None) -> list[Variant]:
    """Every case (a dict of overrides; none: one empty case) times the cartesian product of
    ``grid``'s axes (in the order given) times seeds 0..seeds-1."""
    if seeds < 1:
        raise ConfigError(f"--seeds: expected at least 1, got {seeds}")
    keys = list(grid)
    out = [Variant({**case, **dict(zip(keys, combo, strict=True))}, k) for case in (cases or [{}])
           for combo in itertools.product(*(grid[key] for key in keys)) for k in range(seeds)]
    ids = [v.id for v in out]
    if len(set(ids)) != len(ids):
        raise ConfigError("the grid repeats a value: two variants would be the same run")
    return out


def tables(overrides: dict[str, Any]) -> dict[str, Any]:
    """Dotted keys -> the nested tables :func:`approach_rl.settings.load` takes."""
    out: dict[str, Any] = {}
    for key, value in overrides.items():
        *path, last = key.split(".")
        node = out
        for p in path:
            node = node.setdefault(p, {})
        node[last] = value
    return out
