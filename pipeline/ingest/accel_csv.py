"""Generic accelerometer CSV (manifest ``format = csv``): a header row, then one sample per row.

Columns are found by name, case-insensitively; other columns are ignored. The result is the same
:class:`e4.Accelerometer` the E4 reader returns (g at ``WEARABLE_RATE_HZ``), so windowing is shared.
"""

from __future__ import annotations

import csv
import itertools
import re
from pathlib import Path

import numpy as np
from approach_rl.errors import InputError, reads_text

from .config import WEARABLE_RATE_HZ
from .e4 import Accelerometer, box_filter, fits_windows, resample, warn_implausible

TIME_NAMES = ("time", "timestamp", "t")
AXIS_NAMES = {a: (a, f"a{a}", f"acc_{a}", f"accel_{a}", f"accelerometer_{a}", f"acceleration_{a}",
                  f"{a}_axis", f"accelerometer_acceleration_{a}") for a in "xyz"}
"""Names as devices and apps write them (ActiLife's "Accelerometer X", MetaWear's "x-axis (g)",
phyphox's "Acceleration x (m/s^2)", SensorLog's "accelerometerAccelerationX(G)"): compared after
:func:`_plain`, so case, spaces, '_', '-' and a unit in brackets do not matter. The unit in a
name is not read: the manifest's accel_unit and time_unit are (units are never guessed)."""
HEADER_SEARCH_LINES = 200
"""A device export may open with a preamble (ActiLife 10 lines, GENEActiv 100): the header is
the first of these lines that names x, y and z columns; the lines before it are skipped."""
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
    header, sep, names = _header(path)
    cols = [_column(path, header, names, axis) for axis in "xyz"]
    # with rate_hz the samples are taken as evenly spaced at that rate, and a time column is ignored
    tcol = _column(path, header, names, "time") if rate_hz is None else None
    use = ([tcol] if tcol is not None else []) + cols
    data, lines = _rows(path, sep, len(names), use, header)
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


def _plain(name: str) -> str:
    """A column name without case, spaces, '_', '-', '.' or a trailing unit in brackets."""
    return re.sub(r"[\s_.\-]+", "", re.sub(r"\s*[(\[][^)\]]*[)\]]\s*$", "", name.strip().lower()))


NAMES = {"time": TIME_NAMES, **AXIS_NAMES}
_PLAIN = {what: frozenset(map(_plain, names)) for what, names in NAMES.items()}
"""Each column's accepted names as :func:`_plain` leaves them: built once, not per header line."""


def _header(path: Path) -> tuple[int, str, list[str]]:
    """The header's line number, the separator it uses (phone apps write ',', ';' or tabs)
    and its column names: line 1, or the first line within :data:`HEADER_SEARCH_LINES` that
    names x, y and z (what follows a device's preamble)."""
    with open(path, encoding="utf-8-sig", newline="") as f:
        head = list(itertools.islice(f, HEADER_SEARCH_LINES))
    if not head or not head[0].strip():
        raise InputError(f"{path}:1: expected a header row naming the columns x, y, z, got an empty file")
    first = None
    for lineno, line in enumerate(head, start=1):
        sep = next((c for c in ",;\t" if c in line), ",")
        names = [c.strip() for c in next(csv.reader([line], delimiter=sep, skipinitialspace=True), [])]
        first = first or (sep, names)
        plain = {_plain(n) for n in names}
        if all(plain & _PLAIN[axis] for axis in "xyz"):
            return lineno, sep, names
    return 1, *first  # no line names them: line 1's names go into the error


def _column(path: Path, header: int, names: list[str], what: str) -> int:
    """The index of the one column the header names ``what`` ("time", "x", "y" or "z")."""
    accepted = NAMES[what]
    found = [i for i, n in enumerate(names) if _plain(n) in _PLAIN[what]]
    if len(found) > 1:
        raise InputError(f"{path}:{header}: expected one {what} column, got {len(found)}: "
                         f"{', '.join(names[i] for i in found)}")
    if not found:
        hint = " (or set rate_hz in the manifest for a file without one)" if what == "time" else (
            f"; lines before a header are skipped, up to line {HEADER_SEARCH_LINES}: a file with no "
            "header row needs one added")
        article = "an" if what == "x" else "a"
        raise InputError(f"{path}:{header}: expected {article} {what} column named {' or '.join(accepted[:3])} "
                         f"(or as devices name it: docs/data.md){hint}, got the header {','.join(names)}")
    return found[0]


def _rows(path: Path, sep: str, width: int, use: list[int], header: int) -> tuple[np.ndarray, np.ndarray]:
    """The used columns as float64 and each row's file line. Fast parse first; when it fails (or
    leaves a blank), the slow scan finds the first bad line to name it. Blank lines are skipped."""
    import pandas as pd  # here, not at the top: a 0.25 s import that only reading a CSV needs, not every command

    try:
        # no column names: with names, pandas takes a row's extra fields for the row index and
        # shifts the axes; a width other than the header's goes to the slow scan, which names it
        df = pd.read_csv(path, sep=sep, header=None, skiprows=header, dtype=np.float64,
                         skipinitialspace=True, skip_blank_lines=False, encoding="utf-8-sig", engine="c")
        arr = df[use].to_numpy() if df.shape[1] == width else np.zeros((0, len(use)))
        if len(arr) and np.isfinite(arr).all():
            return arr, np.arange(len(arr)) + header + 1
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
        pass
    with open(path, encoding="utf-8-sig", newline="") as f:
        rows = list(csv.reader(f, delimiter=sep))
    vals, lines = [], []
    for lineno, row in enumerate(rows[header:], start=header + 1):
        if not any(c.strip() for c in row):
            continue
        if len(row) != width:
            raise InputError(f"{path}:{lineno}: expected {width} fields as in the header, got {len(row)}")
        try:
            v = [float(row[i]) for i in use]
        except ValueError:
            comma = sep != "," and any(re.fullmatch(r"-?\d+,\d+", row[i].strip()) for i in use)
            raise InputError(f"{path}:{lineno}: expected numbers in the time and x, y, z columns, "
                             f"got {sep.join(row)!r}"
                             + (": a decimal comma? save the file with '.' as the decimal mark" if comma else "")
                             + ("" if comma or len(use) == 3 else "; a time column of dates or clock "
                                "times is not read: leave time_unit empty and give rate_hz")) from None
        if not np.isfinite(v).all():
            raise InputError(f"{path}:{lineno}: expected finite numbers, got {sep.join(row)!r}")
        vals.append(v)
        lines.append(lineno)
    if not vals:
        raise InputError(f"{path}:{header + 1}: expected accelerometer rows after the header, got none")
    return np.array(vals), np.array(lines)


def _check_times(path: Path, t: np.ndarray, lines: np.ndarray) -> None:
    dt = np.diff(t)
    for bad, what in ((dt <= 0, "increasing time"), (dt > MAX_GAP_S, f"samples at most {MAX_GAP_S:g} s apart")):
        if bad.any():
            i = int(np.argmax(bad)) + 1
            # epoch seconds (1.7e9) need their decimals: at 9 digits two samples looked alike
            def sec(v: float) -> str:
                return f"{v:.3f}" if abs(v) >= 1e5 else f"{v:.9g}"
            raise InputError(f"{path}:{lines[i]}: expected {what}, got {sec(t[i])} s after {sec(t[i - 1])} s "
                             f"({t[i] - t[i - 1]:+.3g} s)")


def _resample_times(xyz: np.ndarray, t: np.ndarray, rate: float) -> np.ndarray:
    """Irregular timestamps onto the 32 Hz grid by linear interpolation, after the same box filter
    as ``e4.resample`` when the mean rate is higher (evenly spaced times then give E4's result)."""
    xyz = box_filter(xyz, rate, WEARABLE_RATE_HZ)
    t_out = np.arange(int(np.floor(t[-1] * WEARABLE_RATE_HZ + 1e-6)) + 1) / WEARABLE_RATE_HZ
    return np.stack([np.interp(t_out, t, xyz[:, k]) for k in range(3)], axis=1)
