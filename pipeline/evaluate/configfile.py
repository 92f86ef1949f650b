"""``approach-rl config``: a commented approach-rl.toml with every stage's defaults, written from
the config dataclasses and their field docstrings; and a small TOML writer."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import json
import math
import textwrap
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from approach_rl import atomic, config
from approach_rl.errors import ApproachRLError


def field_docs(cls: type) -> dict[str, str]:
    """``{field: docstring}`` from the string literal under each field (base classes first)."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for node, nxt in zip(body, body[1:], strict=False):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                    and isinstance(nxt.value.value, str)):
                docs[node.target.id] = inspect.cleandoc(nxt.value.value)
    return docs


# -- values ------------------------------------------------------------------------------------


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def value(v: Any) -> str:
    """One TOML value (``None`` has no TOML form: callers comment the key out)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        text = repr(v)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(v, (str, Path)):
        return json.dumps(str(v), ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_key(k)} = {value(x)}" for k, x in v.items() if x is not None) + "}"
    raise ApproachRLError(f"cannot write {v!r} ({type(v).__name__}) as TOML")


def dumps(doc: Mapping[str, Any]) -> str:
    """A plain TOML document from nested dicts (tables for dicts, ``None`` values dropped)."""
    lines: list[str] = []
    _dump_table(doc, [], lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def _dump_table(doc: Mapping[str, Any], where: list[str], lines: list[str]) -> None:
    scalars = {k: v for k, v in doc.items() if not isinstance(v, Mapping) and v is not None}
    tables = {k: v for k, v in doc.items() if isinstance(v, Mapping)}
    if where and (scalars or not tables):
        lines += ["", "[" + ".".join(map(_key, where)) + "]"]
    lines += [f"{_key(k)} = {value(v)}" for k, v in scalars.items()]
    for k, v in tables.items():
        _dump_table(v, [*where, k], lines)


# -- the commented template --------------------------------------------------------------------


def _comment(text: str, indent: str = "") -> list[str]:
    out = []
    for para in text.splitlines():
        wrapped = textwrap.wrap(para, 94) or [""]
        out += [f"{indent}# {w}".rstrip() for w in wrapped]
    return out


def _dataclass_of(tp: Any) -> type | None:
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return tp
    for arg in typing.get_args(tp):
        found = _dataclass_of(arg)
        if found is not None:
            return found
    return None


def _template_table(cls: type, where: str, lines: list[str], default: Any = None) -> None:
    docs = field_docs(cls)
    hints = typing.get_type_hints(cls)
    instance = default if default is not None else cls()
    doc = inspect.getdoc(cls)
    lines.append("")
    if doc and doc != inspect.getdoc(dataclasses.dataclass):
        lines += _comment(doc.splitlines()[0])
    lines.append(f"[{where}]")
    nested: list[tuple[str, type, Any]] = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        current = getattr(instance, f.name)
        if dataclasses.is_dataclass(current):
            nested.append((f.name, type(current), current))
            continue
        lines += _comment(docs.get(f.name, ""))
        plain = config._plain(dataclasses.asdict(current) if dataclasses.is_dataclass(current)
                              else current)
        if plain is None:
            lines.append(f"# {f.name} =   (unset by default)")
        elif isinstance(plain, Mapping) and not plain:
            inner = _dataclass_of(typing.get_args(hints[f.name])[-1]) if typing.get_args(
                hints[f.name]) else None
            keys = f" with keys {', '.join(x.name for x in dataclasses.fields(inner))}" if inner else ""
            lines += _comment(f"(empty by default; one table per key, e.g. "
                              f"[{where}.{f.name}.<name>]{keys})")
        else:
            lines.append(f"{f.name} = {value(plain)}")
    for name, klass, current in nested:
        _template_table(klass, f"{where}.{name}", lines, current)


def template(stage_tables: list[tuple[str, type]]) -> str:
    """The commented TOML for ``[(table, ConfigClass), ...]``, every value at its default."""
    lines = [
        "# approach-rl configuration: every stage's settings at their defaults.",
        "# Edit a value to change it; delete a line to go back to the default. Unknown keys are",
        "# errors. Command-line flags override this file. Written by `approach-rl config`.",
    ]
    for table, cls in stage_tables:
        _template_table(cls, table, lines)
    return "\n".join(lines) + "\n"


def write(target: Path, text: str, *, force: bool = False) -> Path:
    if Path(target).exists() and not force:
        raise ApproachRLError(f"{target} exists: pass --force to overwrite it, or --show to print")
    return atomic.write_text(target, text)
