"""Typed configs and the TOML file a user edits: reading it, building dataclasses from it, and
writing ``approach-rl config``'s commented template.

Each stage defines a dataclass (one docstring per field, units in the names). The project's
``approach-rl.toml`` holds one table per stage (``[ingest]``, ``[ar]``, ``[sim]``, ...); a key it
does not know is an error, not a silent no-op. Which tables exist, and how they are resolved
into one object, is :mod:`approach_rl.settings`. The resolved config is stored next to every
artifact and inside every model file.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import inspect
import json
import sys
import textwrap
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import tomli_w
from approach_rl import atomic
from approach_rl.errors import ApproachRLError, ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DEFAULT_CONFIG_FILE = Path("approach-rl.toml")
"""Read from the current directory when no ``--config`` is given (absent is fine)."""

T = TypeVar("T")


def load_toml(path: str | Path | None) -> dict[str, Any]:
    """The user's TOML as a dict. ``None`` reads ``approach-rl.toml`` if it exists."""
    if path is None:
        if not DEFAULT_CONFIG_FILE.exists():
            return {}
        path = DEFAULT_CONFIG_FILE
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: config file not found (write one with `approach-rl config`)")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None


def build(cls: type[T], values: Mapping[str, Any] | None = None, *, where: str = "") -> T:
    """Construct dataclass ``cls`` from ``values``, recursing into nested dataclasses.

    Unknown keys and values of the wrong type raise :class:`ConfigError` naming the key.
    """
    values = dict(values or {})
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ConfigError(
            f"[{where or cls.__name__}]: unknown key(s) {', '.join(unknown)}; "
            f"known: {', '.join(sorted(fields))}"
        )
    kwargs = {}
    for name, value in values.items():
        kwargs[name] = _coerce(hints[name], value, f"{where}.{name}" if where else name)
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"[{where or cls.__name__}]: {exc}") from None


def to_dict(cfg: Any) -> dict[str, Any]:
    """A JSON/TOML-safe dict of a config dataclass (tuples become lists, paths strings)."""
    return _plain(dataclasses.asdict(cfg))


def config_hash(cfg: Any) -> str:
    """A stable short hash of a config, for the stage lock and model files."""
    blob = json.dumps(to_dict(cfg) if dataclasses.is_dataclass(cfg) else _plain(cfg), sort_keys=True)
    return hashlib.blake2b(blob.encode(), digest_size=8).hexdigest()


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _coerce(tp: Any, value: Any, key: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(arg, value, key)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{key}: invalid value {value!r}")
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if dataclasses.is_dataclass(value):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a table, got {value!r}")
        return build(tp, value, where=key)
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{key}: expected one of {', '.join(map(repr, args))}, got {value!r}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
            return tuple(_coerce(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
        inner = args[0] if args else Any
        items = [_coerce(inner, v, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (dict, Mapping) or tp is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a table, got {value!r}")
        vt = args[1] if len(args) == 2 else Any
        return {k: _coerce(vt, v, f"{key}.{k}") for k, v in value.items()}
    if tp is Any:
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    if tp is Path:
        if not isinstance(value, (str, Path)):
            raise ConfigError(f"{key}: expected a path, got {value!r}")
        return Path(value)
    return value


# -- `approach-rl config`: the commented template ----------------------------------------------


def field_docs(cls: type) -> dict[str, str]:
    """``{field: docstring}`` from the string literal under each field (base classes first)."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError, SyntaxError):  # no source (a frozen app): no comments
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for node, nxt in zip(body, body[1:], strict=False):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                    and isinstance(nxt.value.value, str)):
                docs[node.target.id] = inspect.cleandoc(nxt.value.value)
    return docs


def _comment(text: str) -> list[str]:
    out = []
    for para in text.splitlines():
        out += [f"# {w}".rstrip() for w in textwrap.wrap(para, 94) or [""]]
    return out


def _dataclass_of(tp: Any) -> type | None:
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return tp
    for arg in typing.get_args(tp):
        found = _dataclass_of(arg)
        if found is not None:
            return found
    return None


def _template_table(cfg: Any, where: str, lines: list[str]) -> None:
    cls = type(cfg)
    docs = field_docs(cls)
    hints = typing.get_type_hints(cls)
    doc = inspect.getdoc(cls)
    lines.append("")
    if doc and doc != inspect.getdoc(dataclasses.dataclass):
        lines += _comment(doc.splitlines()[0])
    lines.append(f"[{where}]")
    nested, subtables = [], []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        current = getattr(cfg, f.name)
        if dataclasses.is_dataclass(current):
            nested.append((f.name, current))
            continue
        lines += _comment(docs.get(f.name, ""))
        plain = _plain(current)
        if plain is None:  # TOML has no null
            lines.append(f"# {f.name} =   (unset by default)")
        elif isinstance(plain, Mapping) and not plain:
            inner = _dataclass_of(hints[f.name])
            keys = f" with keys {', '.join(x.name for x in dataclasses.fields(inner))}" if inner else ""
            lines += _comment(f"(empty by default; one table per key, e.g. "
                              f"[{where}.{f.name}.<name>]{keys})")
        elif isinstance(plain, Mapping):  # a table of its own, after this table's keys
            subtables.append((f.name, docs.get(f.name, ""), plain))
        else:
            lines += tomli_w.dumps({f.name: plain}).rstrip().splitlines()
    for name, text, plain in subtables:
        lines += ["", *_comment(text), f"[{where}.{name}]", *tomli_w.dumps(plain).rstrip().splitlines()]
    for name, current in nested:
        _template_table(current, f"{where}.{name}", lines)


def template(tables: Any) -> str:
    """The commented TOML of ``tables`` (a dataclass whose fields are the tables, such as
    :class:`approach_rl.settings.Settings`), every value as ``tables`` holds it."""
    lines = [
        "# approach-rl configuration: every stage's settings at their defaults.",
        "# Edit a value to change it; delete a line to go back to the default. Unknown keys are",
        "# errors. Command-line flags override this file. Written by `approach-rl config`.",
    ]
    for f in dataclasses.fields(tables):
        _template_table(getattr(tables, f.name), f.name, lines)
    return "\n".join(lines) + "\n"


def write_template(target: Path, text: str, *, force: bool = False) -> Path:
    if Path(target).exists() and not force:
        raise ApproachRLError(f"{target} exists: pass --force to overwrite it, or --show to print")
    return atomic.write_text(target, text)
