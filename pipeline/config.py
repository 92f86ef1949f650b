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
import difflib
import functools
import hashlib
import inspect
import json
import math
import re
import sys
import textwrap
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, TypeVar

import tomli_w
from approach_rl import atomic
from approach_rl.errors import ApproachRLError, ConfigError, utf8

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DEFAULT_CONFIG_FILE = Path("approach-rl.toml")
"""Read from the current directory when no ``--config`` is given (absent is fine)."""

T = TypeVar("T")


@dataclasses.dataclass(frozen=True)
class In:
    """The interval a field's value must lie in, written as the error message shows it:
    ``Annotated[int, In("[1, inf)")]``. ``why`` says what a value past the bound would do."""

    interval: str
    why: str = ""

    @property
    def bounds(self) -> tuple[float, float]:
        lo, hi = (float(x) for x in self.interval[1:-1].split(","))
        return lo, hi

    def __contains__(self, v: float) -> bool:
        lo, hi = self.bounds
        return (lo < v if self.interval[0] == "(" else lo <= v) and (
            v < hi if self.interval[-1] == ")" else v <= hi)


PosInt = Annotated[int, In("[1, inf)")]
NonNegInt = Annotated[int, In("[0, inf)")]
PosFloat = Annotated[float, In("(0, inf)")]
NonNegFloat = Annotated[float, In("[0, inf)")]
Fraction = Annotated[float, In("[0, 1]")]
Seed = NonNegInt
# a seed s owns the episode seeds from 2 s 2**40 on, and keys wrap at 2**64
WORLD_SEED_MAX = 8388607
"""2**23 - 1: seed s owns the episode seeds from 2 s 2**40, and keys wrap at 2**64."""
WorldSeed = Annotated[int, In(f"[0, {WORLD_SEED_MAX}]", "a larger seed would repeat a smaller seed's worlds")]
Episodes = Annotated[int, In("[1, 10000000000]", "10 billion episodes already take days at the "
                                                 "~36,000 episodes/s measured on 2 cores")]
"""A total of episodes (training or test)."""
_THREADS_WHY = "torch and the OS take a C int; more threads than cores only wait"
Threads = Annotated[int, In("[0, 1024]", _THREADS_WHY)]
"""A thread or worker count (0 where it means one per core)."""
PosThreads = Annotated[int, In("[1, 1024]", _THREADS_WHY)]
"""A thread count of at least one."""


class Invalid(ConfigError, ValueError):
    """A field's value outside its type's range; :func:`build` names the table around it."""

    def __init__(self, name: str, value: Any, expected: str) -> None:
        super().__init__(f"{name} = {show(value)}: expected {expected}")
        self.name, self.value, self.expected = name, value, expected


def check_fields(obj: Any) -> None:
    """Raise :class:`Invalid` for a field outside its :class:`In` range or a non-finite float
    anywhere in ``obj`` (tuples, tables, optional values). Each config's ``__post_init__`` calls
    this, so one rule per field type covers the TOML, the flags and configs made in code."""
    for name, tp in _hints(type(obj)).items():
        _check(tp, getattr(obj, name), name)


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    hints = typing.get_type_hints(cls, include_extras=True)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls) if f.init}


def _check(tp: Any, value: Any, name: str) -> None:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if value is None:
        return
    if origin in (typing.Union, types.UnionType):
        _check(next(a for a in args if a is not type(None)), value, name)
    elif origin is Annotated:
        _check(args[0], value, name)
        for rule in args[1:]:
            if isinstance(rule, In) and value not in rule:
                kind = "an integer" if isinstance(value, int) else "a number"
                why = f" ({rule.why})" if rule.why and value > rule.bounds[0] else ""
                raise Invalid(name, value, f"{kind} in {rule.interval}{why}")
    elif isinstance(value, float) and not math.isfinite(value):
        raise Invalid(name, value, "a finite number")
    elif isinstance(value, Mapping):
        for k, v in value.items():
            _check(args[-1] if args else Any, v, f"{name}.{k}")
    elif isinstance(value, (list, tuple)):
        fixed = origin is tuple and args and args[-1] is not Ellipsis
        if fixed and len(value) != len(args):
            raise Invalid(name, value, f"{len(args)} values")
        for i, v in enumerate(value):
            _check(args[i] if fixed else (args[0] if args else Any), v, f"{name}[{i}]")


def show(value: Any) -> str:
    """``value`` as it would be written in the TOML (``nan``, ``true``, ``[0.0, 0.3]``)."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(map(show, value)) + "]"
    return repr(value) if isinstance(value, float) else str(value)


def bad(key: str, value: Any, expected: str) -> ConfigError:
    """``[table] name = value: expected ...`` for the dotted ``key``, which the error keeps
    (``.key``) so :func:`approach_rl.settings.load` can say which file or flag set it."""
    table, _, name = key.rpartition(".")
    return keyed(ConfigError(f"[{table}] {name} = {show(value)}: expected {expected}" if table
                             else f"{name} = {show(value)}: expected {expected}"), key)


def keyed(exc: ConfigError, key: str) -> ConfigError:
    if not getattr(exc, "key", ""):
        exc.key = key  # type: ignore[attr-defined]
    return exc


def unknown(what: str, names: list[str], known: list[str]) -> str:
    """``unknown key(s) fov (did you mean fov_deg?)``, listing every known name only when some
    unknown one has no close match."""
    hints = {n: close(n, known) for n in names}
    # a name with spaces around it is quoted, or "episodes " would read as "episodes"
    listed = ", ".join((repr(n) if n != n.strip() or not n else n) + (f" (did you mean {m}?)" if m else "")
                       for n, m in hints.items())
    return f"unknown {what}(s) {listed}" + ("" if all(hints.values()) else f"; known: {', '.join(known)}")


def close(name: str, known: list[str]) -> str | None:
    """The known name ``name`` is most likely a misspelling of (case-insensitive), if any;
    also a name it starts with (``simulation`` -> ``sim``)."""
    lower = {k.lower(): k for k in known}
    hit = difflib.get_close_matches(name.lower(), list(lower), 1, 0.6)
    hit = hit or [k for k in lower if name.lower().startswith(k) or k.startswith(name.lower())]
    return lower[hit[0]] if hit else None


def config_path(path: str | Path | None) -> Path | None:
    """The file :func:`load_toml` reads for ``path``: it, or ``approach-rl.toml`` where it
    exists when ``path`` is None (else None: the defaults)."""
    if path is None:
        return DEFAULT_CONFIG_FILE if DEFAULT_CONFIG_FILE.exists() else None
    return Path(path)


def load_toml(path: str | Path | None) -> dict[str, Any]:
    """The user's TOML as a dict. ``None`` reads ``approach-rl.toml`` if it exists."""
    path = config_path(path)
    if path is None:
        return {}
    if not path.exists():
        raise ConfigError(f"{path}: config file not found (write one with `approach-rl config`)")
    if path.is_dir():
        raise ConfigError(f"{path}: expected a config file (TOML), got a folder")
    try:
        with utf8(path, ConfigError):
            return tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None


def build(cls: type[T], values: Mapping[str, Any] | None = None, *, where: str = "") -> T:
    """Construct dataclass ``cls`` from ``values``, recursing into nested dataclasses.

    Unknown keys, values of the wrong type and values out of their field's range (see
    :func:`check_fields`) raise :class:`ConfigError` naming the key.
    """
    values = dict(values or {})
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    extra = sorted(set(values) - set(fields))
    if extra:
        raise keyed(ConfigError(f"[{where or cls.__name__}]: {unknown('key', extra, sorted(fields))}"),
                    f"{where}.{extra[0]}" if where else extra[0])
    kwargs = {}
    for name, value in values.items():
        kwargs[name] = _coerce(hints[name], value, f"{where}.{name}" if where else name)
    try:
        return cls(**kwargs)
    except Invalid as exc:
        raise bad(f"{where}.{exc.name}" if where else exc.name, exc.value, exc.expected) from None
    except ConfigError as exc:
        raise keyed(exc, where) from None
    except (TypeError, ValueError) as exc:
        raise keyed(ConfigError(f"[{where or cls.__name__}]: {exc}"), where) from None


def to_dict(cfg: Any) -> dict[str, Any]:
    """A JSON/TOML-safe dict of a config dataclass (tuples become lists, paths strings)."""
    return _plain(dataclasses.asdict(cfg))


def config_hash(cfg: Any) -> str:
    """A stable short hash of a config, for the stage lock and model files."""
    blob = json.dumps(to_dict(cfg) if dataclasses.is_dataclass(cfg) else _plain(cfg), sort_keys=True)
    return hashlib.blake2b(blob.encode(), digest_size=8).hexdigest()


def _plain(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):  # [sim.user_model.PC]'s edits
        return _plain(dataclasses.asdict(obj))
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
                errors.append(exc)
        raise errors[0] if errors else bad(key, value, "a valid value")
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if dataclasses.is_dataclass(value):
            return value
        if not isinstance(value, Mapping):
            raise bad(key, value, "a table")
        return build(tp, value, where=key)
    if origin is typing.Literal:
        if value not in args:
            raise bad(key, value, f"one of {', '.join(map(show, args))}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise bad(key, value, f"a list, written in brackets: [{show(value)}, ...]")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise bad(key, value, f"{len(args)} values")
            return tuple(_coerce(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
        inner = args[0] if args else Any
        items = [_coerce(inner, v, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (dict, Mapping) or tp is dict:
        if not isinstance(value, Mapping):
            raise bad(key, value, "a table")
        vt = args[1] if len(args) == 2 else Any
        return {k: _coerce(vt, v, f"{key}.{k}") for k, v in value.items()}
    if tp is Any:
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise bad(key, value, "true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad(key, value, "an integer")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad(key, value, "a number")
        try:
            return float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise bad(key, f"{str(value)[:12]}... ({len(str(value))} digits)", "a number a float can hold") from None
    if tp is str:
        if not isinstance(value, str):
            raise bad(key, value, "a string")
        return value
    if tp is Path:
        if not isinstance(value, (str, Path)):
            raise bad(key, value, "a path")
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
        lines += _comment(_plain_text(doc.split("\n\n")[0].replace("\n", " ")))  # the first paragraph, whole
    lines.append(f"[{where}]")
    nested, subtables = [], []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        current = getattr(cfg, f.name)
        if dataclasses.is_dataclass(current):
            nested.append((f.name, current))
            continue
        plain = _plain(current)
        if isinstance(plain, Mapping) and plain:  # a table of its own, after this table's keys
            subtables.append((f.name, docs.get(f.name, ""), plain))
            continue
        lines += _comment(_plain_text(docs.get(f.name, "")))
        if plain is None:  # TOML has no null
            lines.append(f"# {f.name} =   (unset by default)")
        elif isinstance(plain, Mapping) and not plain:
            inner = _dataclass_of(hints[f.name])
            keys = f" with keys {', '.join(x.name for x in dataclasses.fields(inner))}" if inner else ""
            lines += _comment(f"(empty by default; one table per key, e.g. "
                              f"[{where}.{f.name}.<name>]{keys})")
        else:
            lines += tomli_w.dumps({f.name: plain}).rstrip().splitlines()
    for name, text, plain in subtables:
        nested_plain: Any = {name: _unset_dropped(plain)}
        for part in reversed(where.split(".")):  # tomli_w writes [where.name] or [where.name.PC]
            nested_plain = {part: nested_plain}
        lines += ["", *_comment(_plain_text(text)), *tomli_w.dumps(nested_plain).rstrip().splitlines()]
    for name, current in nested:
        _template_table(current, f"{where}.{name}", lines)


def _unset_dropped(plain: Any) -> Any:
    """``plain`` without its None values, which TOML cannot write: an unset key is left out
    (``[sim.user_model.PC]`` holding only the edited keys)."""
    if isinstance(plain, Mapping):
        return {k: _unset_dropped(v) for k, v in plain.items() if v is not None}
    return plain


def _plain_text(doc: str) -> str:
    """A docstring as a TOML comment reads it: Sphinx roles and double backticks dropped."""
    return re.sub(r":\w+:`~?([^`]+)`", r"\1", doc).replace("``", "")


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
    if Path(target).is_dir():
        raise ConfigError(f"{target} is a folder: give a file name, e.g. --out {Path(target) / 'approach-rl.toml'}")
    if Path(target).exists() and not force:
        raise ApproachRLError(f"{target} exists: pass --force to overwrite it, or --show to print")
    return atomic.write_text(target, text)
