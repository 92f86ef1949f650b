"""Write artifacts all-or-nothing: to a temporary file beside the target, then rename."""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from approach_rl.errors import ApproachRLError

TEMP_NAME = re.compile(r"\..+\.[a-z0-9_]{8}\.tmp")
"""The temporary files :func:`atomic_path` makes (and ``mkstemp`` made before it): what a
killed run leaves behind, and all :func:`approach_rl.stages.folder_lock` sweeps."""


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``target`` on success.

    On any exception the temporary file is removed, so a crash never leaves a partial artifact.
    An OS error while writing (a read-only folder, a full disk) becomes :func:`io_error` for
    ``target``.
    """
    target = Path(target)
    tmp = target.parent / f".{target.name}.{secrets.token_hex(4)}.tmp"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        # created 0666 less the umask, as any artifact (mkstemp's 0600 hid them from the group)
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        yield tmp
        os.replace(tmp, target)
    except OSError as exc:  # one from reading some other file inside the block is not ours
        if exc.filename is not None and Path(exc.filename) not in (tmp, target, *target.parents):
            raise
        raise io_error(exc, target) from None
    finally:
        with contextlib.suppress(OSError):  # the folder may not exist: the error above says why
            tmp.unlink(missing_ok=True)


def open_append(path: str | os.PathLike[str]):
    """Open ``path`` (created if missing) to read and append: a lock or a log. A symbolic link
    there is refused in one line, never followed: a project or a sweep store from someone else
    could point one at a file of the user's, which a lock would truncate."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW, 0o666)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ApproachRLError(f"{path}: expected a file approach-rl writes, got a symbolic link; "
                                  "delete the link and run again") from None
        raise io_error(exc, path) from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise ApproachRLError(f"{path}: expected a file approach-rl writes, got something else; delete it and run again")
    return os.fdopen(fd, "a+", encoding="utf-8")


def io_error(exc: OSError, target: str | os.PathLike[str] | None = None) -> ApproachRLError:
    """The one line for an OS error: ``cannot write TARGET: no space left on device`` for an
    artifact being written, else ``FILE: permission denied`` for the file the OS names."""
    why = os.strerror(exc.errno).lower() if exc.errno else str(exc)
    if target is not None:
        return ApproachRLError(f"cannot write {target}: {why}")
    return ApproachRLError(f"{exc.filename}: {why}" if exc.filename else why)


def write_text(target: str | os.PathLike[str], text: str) -> Path:
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(target)


def write_json(target: str | os.PathLike[str], obj: Any) -> Path:
    return write_text(target, json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n")


def _json_default(obj: Any) -> Any:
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
        with open(path, "rb") as f:
            zipped = f.read(4) == b"PK\x03\x04"
    except OSError as exc:
        raise errors.InputError(f"{path}: expected {expected}; cannot read it: {exc.strerror}") from None
    if not zipped:  # torch.save writes a zip archive; torch's own error for anything else is a bare KeyError
        raise errors.InputError(f"{path}: expected {expected}; it is not a file torch.save wrote "
                                "(no zip archive)")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a foreign, corrupt or crafted file
        text = str(exc)
        reason = text.strip().splitlines()[0] if text.strip() else type(exc).__name__
        if "central directory" in text or "failed reading" in text or isinstance(exc, OSError):
            # torch reports a file cut short as the zip reader's error or a bare
            # "[Errno 22] Invalid argument", depending on where the cut falls
            reason = "the archive is truncated or damaged"
        elif "Unsupported global" in text or "Weights only load failed" in text:
            reason = "it holds objects other than tensors and plain data, which are never loaded"
        raise errors.InputError(f"{path}: expected {expected}; cannot load it: {reason[:200]}") from None


def sha256(path: str | os.PathLike[str]) -> str:
    """The hex sha256 of a file's bytes: what a model's provenance names (an export's sidecar,
    the P1 a P2 was trained after)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
