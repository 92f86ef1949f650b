"""What a sweep runs: the grid of overrides (``--set`` flags or a SPEC.toml) times the seeds.

A variant is one point of the cartesian product and one seed. Its id is a readable slug plus a
short content hash of its overrides and seed, so the same variant gets the same folder in every
sweep of that name, whatever order the keys were given in.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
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
        # the key's last part is cleaned like the value: a free-form name ([sim] actions) must
        # not put a '/' or an absolute path into a folder name
        parts = [f"{_slug(k.rsplit('.', 1)[-1], '_')}-{_slug(v)}" for k, v in sorted(self.overrides.items())]
        slug = "_".join([*parts, f"s{self.seed}"])[:60]
        return f"{slug}-{digest}"


NAME_CHARS = "A-Za-z0-9._-"
NAME = re.compile(rf"[A-Za-z0-9][{NAME_CHARS}]*")
"""A sweep's name: one folder under runs/ and reports/sweep/, never a way out of them."""


def default_name(spec: Path | None, keys: list[str]) -> str:
    """A sweep's name when neither ``--name`` nor the spec's ``name`` gives one: the spec
    file's stem, else the swept keys' last parts (``r2_form-p2_failure_reward``), so two
    unnamed sweeps of other keys do not write one summary over the other."""
    text = spec.stem if spec is not None else "-".join(k.rsplit(".", 1)[-1] for k in keys)
    return re.sub(rf"[^{NAME_CHARS}]+", "-", text).lstrip("._-")[:60].rstrip("._-") or "sweep"


def _slug(v: Any, keep: str = ".") -> str:
    text = json.dumps(v) if not isinstance(v, str) else v
    return re.sub(rf"[^A-Za-z0-9{re.escape(keep)}+-]+", "", text.replace(" ", "")) or "x"


def plain(value: Any, where: str) -> Any:
    """``value`` if it is what a setting can hold (a string, number, boolean, or a list or table
    of them); TOML's dates and times are refused here, in one line, not as a traceback later."""
    ok = (isinstance(value, (str, int, float, bool))
          or (isinstance(value, list) and all(plain(v, where) is v for v in value))
          or (isinstance(value, dict) and all(plain(v, where) is v for v in value.values())))
    if not ok:
        raise ConfigError(f"{where}: expected a string, number, boolean or a list of them, got "
                          f"{type(value).__name__} {value}")
    return value


def dotted(key: str) -> bool:
    """Whether ``key`` is a ``TABLE.KEY`` (``sim.r2_form``, ``policy.p1.lr``): the shape every
    swept key has, in ``[grid]``, ``[[cases]]`` and ``--set``."""
    return "." in key and all(key.split("."))


def _check_key(key: str, where: str) -> None:
    if not dotted(key):
        raise ConfigError(f"{where} {key!r}: expected \"TABLE.KEY\" (e.g. sim.r2_form)")


def parse_value(text: str) -> Any:
    """A value as TOML reads it (``0`` int, ``-1.5`` float, ``true``, ``[0.5, 1.0]``), else the
    bare string (``literal``)."""
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()
    return plain(value, f"--set value {text.strip()!r}")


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
        if not eq or not dotted(key) or not parts or not all(p.strip() for p in parts):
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
    except IsADirectoryError:
        raise ConfigError(f"{path}: expected a sweep spec (a TOML file), got a folder") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: expected UTF-8 TOML text, got byte {exc.object[exc.start]:#04x} "
                          f"at offset {exc.start}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    extra = sorted(set(doc) - {"sweep", "grid", "cases"})
    if extra:
        raise ConfigError(f"{path}: unknown table(s) {', '.join(extra)}; expected [sweep], [grid] and [[cases]]")
    for table in ("sweep", "grid"):
        if not isinstance(doc.get(table, {}), dict):
            raise ConfigError(f"{path}: {table} = {config.show(doc[table])}: expected a [{table}] table")
    opts = dict(doc.get("sweep", {}))
    if bad := sorted(set(opts) - set(SPEC_KEYS)):
        raise ConfigError(f"{path}: [sweep] unknown key(s) {', '.join(bad)}; known: {', '.join(sorted(SPEC_KEYS))}")
    for key, (kind, what) in SPEC_KEYS.items():
        # bool("false") is True and int(2.7) is 2: a wrong type must not run another sweep
        if key in opts and (not isinstance(opts[key], kind) or isinstance(opts[key], bool) != (kind is bool)
                            or (kind is int and opts[key] < (1 if key == "seeds" else 0))):
            raise ConfigError(f"{path}: [sweep] {key} = {config.show(opts[key])}: expected {what}")
    for k, v in doc.get("grid", {}).items():
        if isinstance(v, dict) and v:
            # TOML reads an unquoted sim.r2_form = [...] as a table sim holding r2_form
            inner = next(iter(v))
            raise ConfigError(f"{path}: [grid] {k}.{inner}: put the key in quotes, \"{k}.{inner}\" = [...] "
                              f"(unquoted, TOML reads {k} as a table)")
    grid = {k: (v if isinstance(v, list) else [v]) for k, v in doc.get("grid", {}).items()}
    for k, v in grid.items():
        _check_key(k, f"{path}: [grid]")
        if not v:
            raise ConfigError(f"{path}: [grid] {k!r}: expected \"TABLE.KEY\" = [values...]")
        for value in v:
            plain(value, f"{path}: [grid] {k!r}")
    cases = doc.get("cases", [])
    if not isinstance(cases, list) or not all(isinstance(c, dict) and c for c in cases):
        raise ConfigError(f"{path}: cases: expected [[cases]] tables of \"TABLE.KEY\" = value")
    for i, c in enumerate(cases, 1):
        if bad := [k for k in c if not dotted(k) or k in grid]:
            raise ConfigError(f"{path}: [[cases]] {i}: {', '.join(map(repr, bad))}: expected \"TABLE.KEY\" keys "
                              "not also in [grid]")
        for k, value in c.items():
            plain(value, f"{path}: [[cases]] {i} {k!r}")
    if cases:
        opts["cases"] = cases
    return opts, grid


def spec_config(spec: Path, value: str) -> Path:
    """A spec's ``config = "..."``: read beside the spec (not wherever the command runs), and
    only inside the spec's folder or the project folder: a spec from someone else is data,
    not a way to read any file on the machine as settings."""
    path = Path(value) if Path(value).is_absolute() else Path(spec).parent / value
    real = Path(os.path.realpath(path))
    homes = [Path(os.path.realpath(Path(spec).parent)), Path(os.path.realpath("."))]
    if not any(real == h or h in real.parents for h in homes):
        raise ConfigError(f"{spec}: [sweep] config = {value!r}: expected a file inside the spec's folder "
                          "or the project folder; pass another with -c")
    return path


def variants(grid: dict[str, list[Any]], seeds: int, cases: list[dict[str, Any]] | None = None) -> list[Variant]:
    """Every case (a dict of overrides; none: one empty case) times the cartesian product of
    ``grid``'s axes (in the order given) times seeds 0..seeds-1."""
    if seeds < 1:
        raise ConfigError(f"--seeds: expected at least 1, got {seeds}")
    keys = list(grid)
    out = [Variant({**case, **dict(zip(keys, combo, strict=True))}, k) for case in (cases or [{}])
           for combo in itertools.product(*(grid[key] for key in keys)) for k in range(seeds)]
    for v in out[:1]:
        tables(v.overrides)  # a key that is both a setting and a table: one line, before anything
    ids = [v.id for v in out]
    if len(set(ids)) != len(ids):
        twice = next(v for v in out if ids.count(v.id) > 1)
        raise ConfigError(f"the grid repeats a value: two variants would be the same run "
                          f"({', '.join(f'{k}={config.show(x)}' for k, x in twice.overrides.items())}, seed {twice.seed})")
    return out


def tables(overrides: dict[str, Any]) -> dict[str, Any]:
    """Dotted keys -> the nested tables :func:`approach_rl.settings.load` takes."""
    out: dict[str, Any] = {}
    for key, value in overrides.items():
        *path, last = key.split(".")
        node = out
        for i, p in enumerate(path):
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(f"sweep: {key!r} and {'.'.join(path[:i + 1])!r} both swept: one is a "
                                  "setting, so the other cannot be a key inside it")
        if isinstance(node.get(last), dict):
            raise ConfigError(f"sweep: {key!r} is swept and so are keys inside it: give one or the other")
        node[last] = value
    return out
