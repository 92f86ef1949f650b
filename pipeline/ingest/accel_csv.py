"""Generic accelerometer CSV (manifest ``format = csv``): a header row, then one sample per row.

Columns are found by name, case-insensitively; other columns are ignored. The result is the same
:class:`e4.Accelerometer` the E4 reader returns (g at ``WEARABLE_RATE_HZ``), so windowing is shared.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from approach_rl.errors import InputError, reads_text

from .config import WEARABLE_RATE_HZ
from .e4 import Accelerometer, box_filter, fits_windows, resample, warn_implausible

TIME_NAMES = ("time", "timestamp", "t")
AXIS_NAMES = {"x": ("x", "ax", "acc_x"), "y": ("y", "ay", "acc_y"), "z": ("z", "az", "acc_z")}
SECONDS_PER = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
STANDARD_GRAVITY = 9.80665
"""m/s^2 per g (the SI definition; Android and Apple export m/s^2 with it)."""
RATE_RANGE_HZ = (1.0, 10_000.0)
"""Accelerometers sample at a few to a few thousand Hz: a median step outside this range means
the time column was read in the wrong unit (milliseconds as nanoseconds is 10^6 too fast)."""
MAX_GAP_S = 1.0
"""Longest gap between timestamps that is bridged by interpolation: a longer one (watch off, lost
connection) would become invented windows of straight lines, so it stops with its line."""


@reads_text
def read_csv(path: Path, time_unit: str, rate_hz: float | None, accel_unit: str) -> Accelerometer:
    """Read one CSV; ``time_unit`` when it has a time column, else ``rate_hz`` (see manifest._options)."""
    path = Path(path)
    with open(path, encoding="utf-8-sig", newline="") as f:
        head = f.readline()
    if not head.strip():
        raise InputError(f"{path}:1: expected a header row naming the columns x, y, z, got an empty file")
    # the separator is the header's: phone apps write ',', ';' or tabs
    sep = next((c for c in ",;\t" if c in head), ",")
    names = [c.strip().lower() for c in next(csv.reader([head], delimiter=sep))]
    cols = [_column(path, names, axis, AXIS_NAMES[axis]) for axis in "xyz"]
    # with rate_hz the samples are taken as evenly spaced at that rate, and a time column is ignored
    tcol = _column(path, names, "time", TIME_NAMES) if rate_hz is None else None
    use = ([tcol] if tcol is not None else []) + cols
    data, lines = _rows(path, sep, len(names), use)
    xyz = data[:, -3:] / (STANDARD_GRAVITY if accel_unit == "m/s^2" else 1.0)
    if (huge := ~fits_windows(xyz).all(axis=1)).any():
        i = int(np.argmax(huge))
        raise InputError(f"{path}:{lines[i]}: expected x, y, z that fit a float32, got {xyz[i].tolist()} g")
    warn_implausible(path, xyz, f"read as the manifest's accel_unit {accel_unit}",
                     low="is the file in g, or was gravity removed?", high="is the file in m/s^2?")
    if tcol is None:
        return Accelerometer(0.0, float(rate_hz), resample(xyz, rate_hz, WEARABLE_RATE_HZ).astype(np.float32))
    t = data[:, 0] * SECONDS_PER[time_unit]
    # the median step, not the mean: one bad timestamp is _check_times' to name by its line
    typical = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    if typical > 0 and not RATE_RANGE_HZ[0] <= 1.0 / typical <= RATE_RANGE_HZ[1]:
        raise InputError(f"{path}: expected a time column in {time_unit} giving {RATE_RANGE_HZ[0]:g}-"
                         f"{RATE_RANGE_HZ[1]:,.0f} samples a second, got {1.0 / typical:.3g} Hz: is the "
                         f"manifest's time_unit ({', '.join(SECONDS_PER)}) the file's?")
    _check_times(path, t, lines)
    rate = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else WEARABLE_RATE_HZ
    return Accelerometer(float(t[0]), float(rate), _resample_times(xyz, t - t[0], rate).astype(np.float32))


def _column(path: Path, names: list[str], what: str, accepted: tuple[str, ...]) -> int:
    found = [i for i, n in enumerate(names) if n in accepted]
    if len(found) > 1:
        raise InputError(f"{path}:1: expected one {what} column, got {len(found)}: "
                         f"{', '.join(names[i] for i in found)}")
    if not found:
        hint = " (or set rate_hz in the manifest for a file without one)" if what == "time" else ""
        raise InputError(f"{path}:1: expected a {what} column named {' or '.join(accepted)}{hint}, "
                         f"got the header {','.join(names)}")
    return found[0]


def _rows(path: Path, sep: str, width: int, use: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The used columns as float64 and each row's file line. Fast parse first; when it fails (or
    leaves a blank), the slow scan finds the first bad line to name it. Blank lines are skipped."""
    import pandas as pd  # here, not at the top: a 0.25 s import that only reading a CSV needs, not every command

    try:
        # no column names: with names, pandas takes a row's extra fields for the row index and
        # shifts the axes; a width other than the header's goes to the slow scan, which names it
        df = pd.read_csv(path, sep=sep, header=None, skiprows=1, dtype=np.float64,
                         skipinitialspace=True, skip_blank_lines=False, encoding="utf-8-sig", engine="c")
        arr = df[use].to_numpy() if df.shape[1] == width else np.zeros((0, len(use)))
        if len(arr) and np.isfinite(arr).all():
            return arr, np.arange(len(arr)) + 2
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
        pass
    with open(path, encoding="utf-8-sig", newline="") as f:
        rows = list(csv.reader(f, delimiter=sep))
    vals, lines = [], []
    for lineno, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) != width:
            raise InputError(f"{path}:{lineno}: expected {width} fields as in the header, got {len(row)}")
        try:
            v = [float(row[i]) for i in use]
        except ValueError:
            raise InputError(f"{path}:{lineno}: expected numbers in the time and x, y, z columns, "
                             f"got {sep.join(row)!r}") from None
        if not np.isfinite(v).all():
            raise InputError(f"{path}:{lineno}: expected finite numbers, got {sep.join(row)!r}")
        vals.append(v)
        lines.append(lineno)
    if not vals:
        raise InputError(f"{path}:2: expected accelerometer rows after the header, got none")
    return np.array(vals), np.array(lines)


def _check_times(path: Path, t: np.ndarray, lines: np.ndarray) -> None:
    dt = np.diff(t)
    for bad, what in ((dt <= 0, "increasing time"), (dt > MAX_GAP_S, f"samples at most {MAX_GAP_S:g} s apart")):
        if bad.any():
            i = int(np.argmax(bad)) + 1
            raise InputError(f"{path}:{lines[i]}: expected {what}, got {t[i]:.9g} s after {t[i - 1]:.9g} s")


def _resample_times(xyz: np.ndarray, t: np.ndarray, rate: float) -> np.ndarray:
    """Irregular timestamps onto the 32 Hz grid by linear interpolation, after the same box filter
    as ``e4.resample`` when the mean rate is higher (evenly spaced times then give E4's result)."""
    xyz = box_filter(xyz, rate, WEARABLE_RATE_HZ)
    t_out = np.arange(int(np.floor(t[-1] * WEARABLE_RATE_HZ + 1e-6)) + 1) / WEARABLE_RATE_HZ
    return np.stack([np.interp(t_out, t, xyz[:, k]) for k in range(3)], axis=1)
