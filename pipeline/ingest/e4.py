"""Empatica E4 ``ACC.csv``: two header rows (start time, sample rate), then integers in 1/64 g."""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from approach_rl.console import warn
from approach_rl.errors import InputError, reads_text

from .config import WEARABLE_RATE_HZ

COUNTS_PER_G = 64.0
"""E4 accelerometer resolution: 1/64 g per count (+-2 g range, clipped to -128..127)."""


@dataclass(frozen=True)
class Accelerometer:
    start_unix_s: float
    """Session start from header row 1 (unix time, UTC)."""
    rate_hz: float
    """Sample rate from header row 2, before resampling."""
    xyz_g: np.ndarray
    """(T, 3) float32 in g, at ``WEARABLE_RATE_HZ``."""


def acc_file(recording: Path) -> Path:
    return recording / "ACC.csv" if recording.is_dir() else recording


@reads_text
def read_acc(path: Path) -> Accelerometer:
    """Read and validate one ``ACC.csv``, resampled to 32 Hz."""
    path = Path(path)
    with open(path, "rb") as raw:
        if raw.read(4) == b"PK\x03\x04":  # E4 Connect downloads each session as a zip archive
            raise InputError(f"{path}: expected an E4 export folder or its ACC.csv, got a zip archive: "
                             "extract it and point the manifest's recording at the folder")
        raw.seek(0)
        with io.TextIOWrapper(raw, encoding="utf-8-sig", newline="") as f:
            head = [f.readline(), f.readline()]
    if not head[0].strip():
        raise InputError(f"{path}:1: expected the E4 header row (session start time), got an empty file")
    start = _header_row(path, 1, head[0], "session start time (unix s)")
    if not head[1].strip():
        raise InputError(f"{path}:2: expected the E4 sample-rate row, got nothing")
    rate = _header_row(path, 2, head[1], "sample rate (Hz)")
    if not rate > 0:
        raise InputError(f"{path}:2: expected a sample rate > 0 Hz, got {rate:g}")
    counts = _data_rows(path)
    xyz = counts / COUNTS_PER_G
    # the E4 writes whole counts: a file of values in g (or m/s^2) is another export, read
    # here as 1/64 g without this (a median |a| of 0.016 g instead of about 1)
    warn_implausible(path, xyz, "read as the E4's counts of 1/64 g",
                     low="are the values already in g? (the E4 writes whole counts; give a file in g "
                         "as format csv with accel_unit g, docs/data.md)",
                     high="is the file in another unit?")
    if rate != WEARABLE_RATE_HZ:
        xyz = resample(xyz, rate, WEARABLE_RATE_HZ)
    return Accelerometer(start, rate, xyz.astype(np.float32))


def _header_row(path: Path, lineno: int, line: str, what: str) -> float:
    """E4 repeats each header value once per column (``1680686620.000000, 1680686620.000000, ...``);
    a data row in its place (``-34,-23,45``) means the header rows were stripped."""
    fields = [c.strip() for c in line.strip().split(",")]
    if lineno == 1 and len(fields) == 1 and path.name.lower() != "acc.csv":
        # BVP, EDA, HR and TEMP have one column: another file of the same export
        raise InputError(f"{path}:1: expected the E4's ACC.csv (three axes), got a one-column file: point "
                         "the manifest's recording at the export folder or its ACC.csv")
    try:
        values = [float(c) for c in fields]
    except ValueError:
        raise InputError(
            f"{path}:{lineno}: expected the E4 header row ({what}, repeated per column), got {line.strip()!r}"
        ) from None
    if len(values) != 3 or len(set(values)) != 1 or not np.isfinite(values[0]):
        raise InputError(
            f"{path}:{lineno}: expected the E4 header row ({what}, repeated per column), got "
            f"{line.strip()!r} (were the two header rows stripped?)"
        )
    return values[0]


def _data_rows(path: Path) -> np.ndarray:
    import pandas as pd  # here, not at the top: a 0.25 s import that only reading a recording needs, not every command

    try:
        # no column names: with names, pandas would take a fourth column for the row index and
        # shift the axes by one
        df = pd.read_csv(path, header=None, skiprows=2, dtype=np.float64, skipinitialspace=True, engine="c")
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
        df = None
    if df is None or df.shape[1] != 3 or not fits_windows(df.to_numpy() / COUNTS_PER_G).all():
        _find_bad_row(path)
    if len(df) == 0:
        raise InputError(f"{path}:3: expected accelerometer rows x,y,z after the header, got none")
    return df.to_numpy()


PLAUSIBLE_G = (0.25, 4.0)
"""Median |a| a worn band can give: about 1 g (gravity) plus movement. Outside it, the unit is
most likely another one (m/s^2 read as g is 9.8 g, g read as E4 counts 0.016 g), or gravity
was removed; warned of, never guessed."""


def warn_implausible(path: Path, g: np.ndarray, read_as: str, *, low: str, high: str) -> None:
    """Warn when the median |a| of ``g`` (T, 3) lies outside :data:`PLAUSIBLE_G`: the reader
    most likely used the wrong unit (``low`` / ``high``: what to check, below / above)."""
    typical = float(np.median(np.linalg.norm(g, axis=1))) if len(g) else 1.0
    if not PLAUSIBLE_G[0] <= typical <= PLAUSIBLE_G[1]:
        warn(f"{path}: the median |a| is {typical:.3g} g {read_as}, where a worn band gives about "
             f"1 g: {high if typical > PLAUSIBLE_G[1] else low}")


def fits_windows(g: np.ndarray) -> np.ndarray:
    """Accelerations in g that are finite and stay finite as the windows' float32 (1e300 would
    be inf there); the E4 and CSV readers both hold their values to it."""
    return np.isfinite(g) & (np.abs(g) <= np.finfo(np.float32).max)


def _find_bad_row(path: Path) -> None:
    """The fast parser failed: find the first offending line to name it."""
    with open(path, encoding="utf-8-sig", newline="") as f:
        lines = f.read().splitlines()
    if len(lines) <= 2:
        raise InputError(f"{path}:3: expected accelerometer rows x,y,z after the header, got none")
    for lineno, line in enumerate(lines[2:], start=3):
        fields = [c.strip() for c in line.split(",")]
        if len(fields) != 3:
            raise InputError(f"{path}:{lineno}: expected 3 values x,y,z, got {len(fields)}: {line!r}")
        try:
            values = [float(c) for c in fields]
        except ValueError:
            raise InputError(f"{path}:{lineno}: expected 3 numbers x,y,z, got {line!r}") from None
        if not all(fields):
            raise InputError(f"{path}:{lineno}: expected 3 numbers x,y,z, got {line!r}")
        if not fits_windows(np.array(values) / COUNTS_PER_G).all():
            raise InputError(f"{path}:{lineno}: expected 3 finite numbers x,y,z (counts of 1/64 g), got {line!r}")
    raise InputError(f"{path}: expected rows of 3 numbers x,y,z, got an unparseable file")


def box_filter(x: np.ndarray, rate_hz: float, target_hz: float) -> np.ndarray:
    """Before downsampling ``x`` (samples, axes) from ``rate_hz`` to ``target_hz``: the mean of
    each sample's ``rate_hz / target_hz`` neighbours, so fast motion does not alias."""
    width = int(round(rate_hz / target_hz))
    if width <= 1:
        return x
    kernel = np.ones(width) / width
    padded = np.pad(x, ((width // 2, width - 1 - width // 2), (0, 0)), mode="edge")
    return np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(x.shape[1])], axis=1)


def resample(x: np.ndarray, rate_hz: float, target_hz: float) -> np.ndarray:
    """Linear resampling, after :func:`box_filter` when downsampling."""
    n = x.shape[0]
    if n == 0:
        return x
    x = box_filter(x, rate_hz, target_hz)
    t_in = np.arange(n) / rate_hz
    n_out = int(np.floor((n - 1) / rate_hz * target_hz)) + 1
    t_out = np.arange(n_out) / target_hz
    return np.stack([np.interp(t_out, t_in, x[:, k]) for k in range(x.shape[1])], axis=1)
