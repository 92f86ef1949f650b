"""Opening an HDF5 input, which may be a file someone else wrote: read-only, and only if every
byte it can hand out lives in the file itself."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import h5py
from approach_rl.errors import InputError


@contextmanager
def open_h5(path: str | Path, written_by: str) -> Iterator[h5py.File]:
    """``path`` open for reading, or a one-line :class:`InputError`: ``PATH: not an HDF5 file
    written by approach-rl <written_by>`` for anything else, and a refusal for an external or
    soft link, a dataset with external storage, or a virtual dataset. Our writers make none of
    these, and reading through them would open files outside the project."""
    ours = f"{path}: not an HDF5 file written by approach-rl {written_by}"
    try:
        f = h5py.File(path, "r")
    except PermissionError:
        raise InputError(f"cannot read {path}: permission denied") from None
    except OSError:
        raise InputError(ours) from None
    with f:
        _contained(f, path, set())
        try:
            yield f
        except OSError as exc:  # a truncated or corrupted dataset
            raise InputError(f"{ours} (unreadable: {exc})") from None


def _contained(group: h5py.Group, path: str | Path, seen: set) -> None:
    seen.add(group.id)  # hard links can make cycles
    for name in group:
        where = f"{path}: {group.name.rstrip('/')}/{name}"
        link = group.get(name, getlink=True)
        if isinstance(link, h5py.ExternalLink):
            raise InputError(f"{where} is a link to {link.filename}: refusing an HDF5 input that reads another file")
        if not isinstance(link, h5py.HardLink):
            raise InputError(f"{where} is a {type(link).__name__}: expected only datasets and groups")
        obj = group[name]
        if isinstance(obj, h5py.Dataset) and (obj.external or obj.is_virtual):
            raise InputError(f"{where} keeps its data in other files: refusing an HDF5 input that reads them")
        if isinstance(obj, h5py.Group) and obj.id not in seen:
            _contained(obj, path, seen)
