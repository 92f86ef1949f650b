"""Write artifacts all-or-nothing: to a temporary file beside the target, then rename."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``target`` on success.

    On any exception the temporary file is removed, so a crash never leaves a partial artifact.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(target: str | os.PathLike[str], text: str) -> Path:
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(target)


def write_json(target: str | os.PathLike[str], obj: Any) -> Path:
    return write_text(target, json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n")


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_torch(target: str | os.PathLike[str], obj: Any) -> Path:
    """``torch.save`` all-or-nothing and byte-reproducible.

    Saving to the temporary path directly would name the archive's inner folder after the
    random temporary file, so one seed would give different bytes on every run.
    """
    import io

    import torch

    buf = io.BytesIO()
    torch.save(obj, buf)
    with atomic_path(target) as tmp:
        tmp.write_bytes(buf.getvalue())
    return Path(target)


def read_torch(path: str | os.PathLike[str], expected: str) -> Any:
    """Load a file written by :func:`write_torch` as data only, never code.

    ``weights_only=True`` makes torch's unpickler refuse anything but tensors and plain
    containers, so a crafted model file from someone else cannot run code when loaded.
    A file it cannot read raises a one-line :class:`InputError` saying what ``expected`` was.
    """
    import torch
    from approach_rl import errors

    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a foreign, corrupt or crafted file
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if "weights_only" in str(exc) or "Unsupported global" in str(exc):
            reason = "it holds objects other than tensors and plain data, which are never loaded"
        raise errors.InputError(f"{path}: expected {expected}; cannot load it: {reason[:200]}") from None
