"""From per-frame people (OpenPose, or COCO-17 mapped by coco17.py) to one normalised COCO-18 track.

Steps (docs/data.md, "Camera windows"): undo 0-1 coordinates, pick one person per frame,
normalise each frame for position (neck) and scale (torso length), fill short gaps.
"""

from __future__ import annotations

import json

import numpy as np
from approach_rl.console import warn
from approach_rl.errors import InputError

NECK, R_SHOULDER, L_SHOULDER, R_HIP, L_HIP = 1, 2, 5, 8, 11

MAX_COORDINATE = 1e6
"""No camera image is a million pixels wide: a keypoint value beyond this (or not finite) is
refused, since once normalised it would overflow the windows' float32."""


def bad_json(path, what: str, exc: Exception) -> str:
    """The one-line message for a pose file that is not JSON: its line and column where the
    parser stopped (a clip file is thousands of lines; "Expecting value" alone did not say
    where), else the decoding error."""
    if isinstance(exc, json.JSONDecodeError):
        return f"{path}:{exc.lineno}: expected {what}, got invalid or truncated JSON ({exc.msg} at column {exc.colno})"
    return f"{path}: expected {what}, got invalid or truncated JSON ({exc})"


def check_keypoints(where: str, values: np.ndarray) -> np.ndarray:
    """``values`` (keypoints with their confidences) if all finite and within MAX_COORDINATE."""
    bad = ~np.isfinite(values) | (np.abs(values) > MAX_COORDINATE)
    if bad.any():
        i = int(np.flatnonzero(bad.ravel())[0])
        v = values.ravel()[i]
        # a JSON null reads as NaN: name both, since the file shows null
        got = "null or NaN" if np.isnan(v) else f"{v:g}"
        raise InputError(f"{where} expected finite keypoint numbers of at most {MAX_COORDINATE:g} "
                         f"in size, got {got} (value {i + 1} of {values.size})")
    return values


MAX_FRAMES = 3_600_000
"""100 hours at 10 fps (the frame lists alone would take some 200 MB): frame numbers beyond
it are not frame counts but timestamps, or a typo."""


def frame_count(where: str, last: int, first: int = 0) -> int:
    """How many frames there are from number ``first`` (time 0) to ``last``; refused past
    MAX_FRAMES, where file names that are timestamps would mean billions of empty frames."""
    span = last - first + 1
    if span > MAX_FRAMES:
        raise InputError(f"{where}: expected frame numbers that count frames (at most {MAX_FRAMES:,} from "
                         f"the first), got frame {last:,} (timestamps?); number the frames 0, 1, 2, ... in order")
    return span


SPARSE_FILES = 0.1
"""Frame files per frame number below which the names are most likely timestamps."""


def warn_if_sparse(where: str, lowest: int, highest: int, files: int) -> None:
    """A folder whose frame numbers leave most frames without a file (millisecond timestamps as
    names, 33 apart at 30 fps) reads as frames without a person, and every window is dropped;
    say so, since under MAX_FRAMES nothing else would."""
    span = highest - lowest + 1
    if files >= 2 and files < SPARSE_FILES * span:
        warn(f"{where}: {files:,} frame files numbered {lowest:,}-{highest:,}, so {100 * files / span:.0f}% of "
             "those frames have one; if the numbers are timestamps, number the frames 0, 1, 2, ... "
             "(a frame without a file is read as a frame without a person)")


def to_isotropic(frames: list[list[np.ndarray]], aspect: float) -> list[list[np.ndarray]]:
    """OpenPose's ``--keypoint_scale 3`` divides x by the width and y by the height; scaling x back
    by width/height makes both axes share a unit, so the per-frame normalisation below gives the
    same skeleton as pixel input. A recording is taken as 0-1 when no visible coordinate exceeds 1."""
    vis = [p[p[:, 2] > 0, :2] for people in frames for p in people]
    vis = [v for v in vis if v.size]
    if not vis or np.concatenate(vis).max() > 1.0 + 1e-6:
        return frames
    out = []
    for people in frames:
        scaled = []
        for p in people:
            q = p.copy()
            q[:, 0] *= aspect
            scaled.append(q)
        out.append(scaled)
    return out


def _torso(j: np.ndarray) -> float:
    hip = np.nanmean(j[[R_HIP, L_HIP]], axis=0) if not np.isnan(j[[R_HIP, L_HIP], 0]).all() else None
    if hip is None or np.isnan(j[NECK]).any():
        return float("nan")
    return float(np.hypot(*(j[NECK] - hip)))


def _rough_scale(j: np.ndarray) -> float:
    """Torso length, or a third of the visible joints' extent when the torso is not visible."""
    t = _torso(j)
    if np.isfinite(t) and t > 0:
        return t
    v = j[~np.isnan(j[:, 0])]
    if len(v) < 2:
        return float("nan")
    return float(np.hypot(*(v.max(0) - v.min(0)))) / 3.0


def select_people(
    frames: list[list[np.ndarray]], min_conf: float, max_torso: float, max_gap: int
) -> np.ndarray:
    """One (T, 18, 2) track, NaN where a joint (or the whole frame) is missing.

    Several people in a frame: the one whose visible joints moved least since the last chosen
    person (mean displacement under ``max_torso`` torso lengths, looked back at most ``max_gap``
    frames); otherwise the one with the highest summed confidence. OpenPose's ``person_id`` is
    always -1, so continuity is the only tracking there is.
    """
    T = len(frames)
    track = np.full((T, 18, 2), np.nan)
    prev: np.ndarray | None = None
    prev_t = -(10**9)
    for t, people in enumerate(frames):
        cands = []
        for p in people:
            j = p[:, :2].copy()
            j[p[:, 2] <= min_conf] = np.nan
            if (~np.isnan(j[:, 0])).any():
                cands.append((float(p[p[:, 2] > min_conf, 2].sum()), j))
        if not cands:
            continue
        choice = None
        if prev is not None and len(cands) > 1 and t - prev_t <= max_gap + 1:
            scale = _rough_scale(prev)
            best = np.inf
            for _, j in cands:
                both = ~np.isnan(j[:, 0]) & ~np.isnan(prev[:, 0])
                if both.any() and np.isfinite(scale) and scale > 0:
                    d = float(np.hypot(*(j[both] - prev[both]).T).mean()) / scale
                    if d < best:
                        best, choice = d, j
            if best >= max_torso:
                choice = None
        if choice is None:
            choice = max(cands, key=lambda c: c[0])[1]
        track[t] = choice
        prev, prev_t = choice, t
    return track


def fill_gaps(a: np.ndarray, max_gap: int) -> np.ndarray:
    """Linearly interpolate interior NaN runs of at most ``max_gap`` rows, column by column.

    Runs touching either end stay NaN: there is nothing to interpolate towards.
    """
    a = np.array(a, dtype=np.float64, copy=True)
    if max_gap <= 0 or a.shape[0] < 3:
        return a
    flat = a.reshape(a.shape[0], -1)
    idx = np.arange(flat.shape[0])
    for k in range(flat.shape[1]):
        col = flat[:, k]
        bad = np.isnan(col)
        if not bad.any() or bad.all():
            continue
        good = ~bad
        filled = np.interp(idx, idx[good], col[good])
        # length of the NaN run each missing row belongs to, and whether it is interior
        edges = np.diff(np.concatenate(([0], bad.astype(np.int8), [0])))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        for s, e in zip(starts, stops, strict=False):
            if e - s <= max_gap and s > 0 and e < len(col):
                col[s:e] = filled[s:e]
    return flat.reshape(a.shape)


def normalise(track: np.ndarray, max_gap: int) -> tuple[np.ndarray, np.ndarray]:
    """Centre each frame on the neck (else mid-shoulders) and divide by the torso length
    (neck to mid-hip); short gaps in centre, scale and joints are interpolated, and frames
    whose torso is hidden take the segment's median torso length.

    Returns the (T, 18, 2) normalised track (NaN where still missing) and a (T,) mask of
    frames with a usable person (a known centre and scale).
    """
    track.shape[0]
    centre = track[:, NECK].copy()
    no_neck = np.isnan(centre[:, 0])
    mid_sh = (track[:, R_SHOULDER] + track[:, L_SHOULDER]) / 2
    centre[no_neck] = mid_sh[no_neck]
    hips = track[:, [R_HIP, L_HIP]]
    with np.errstate(invalid="ignore"), _quiet():
        hip = np.nanmean(hips, axis=1)
    scale = np.hypot(*(track[:, NECK] - hip).T)
    scale[~(scale > 0)] = np.nan
    centre = fill_gaps(centre, max_gap)
    scale = fill_gaps(scale[:, None], max_gap)[:, 0]
    have_centre = ~np.isnan(centre[:, 0])
    if np.isfinite(scale).any():
        scale[np.isnan(scale) & have_centre] = np.nanmedian(scale)
    usable = have_centre & np.isfinite(scale)
    out = (track - centre[:, None, :]) / scale[:, None, None]
    return fill_gaps(out, max_gap), usable


class _quiet:
    """Silence numpy's 'mean of empty slice' for frames with both hips missing."""

    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", category=RuntimeWarning)

    def __exit__(self, *exc):
        self._w.__exit__(*exc)
