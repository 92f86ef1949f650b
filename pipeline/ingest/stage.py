"""``approach-rl ingest``: manifest + raw recordings -> ``wearable.h5`` and ``camera.h5``."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np
from approach_rl import atomic, config, stages
from approach_rl.console import info, progress, warn
from approach_rl.errors import InputError
from approach_rl.paths import Paths

from . import accel_csv, coco17, e4, manifest, openpose, pose, report
from .config import (
    CAMERA_WINDOW_FRAMES,
    COCO_JOINTS,
    WEARABLE_RATE_HZ,
    WEARABLE_WINDOW_SAMPLES,
    IngestConfig,
)
from .windows import segment_bounds, window_starts

if TYPE_CHECKING:  # annotations only: settings imports this package
    from approach_rl.settings import Settings


@dataclass
class Windows:
    """The windows of one modality, in manifest order, and what was dropped."""

    modality: str
    width: int
    X: list[np.ndarray] = field(default_factory=list)
    y: list[int] = field(default_factory=list)
    participant: list[str] = field(default_factory=list)
    recording: list[str] = field(default_factory=list)
    start_s: list[float] = field(default_factory=list)
    dropped: Counter = field(default_factory=Counter)
    sources: dict[str, str] = field(default_factory=dict)
    short_lines: list[int] = field(default_factory=list)
    """Manifest lines of the segments too short for one window, so the summary can name them."""
    lines_kept: set[int] = field(default_factory=set)
    """Manifest lines of the segments that gave at least one window."""

    def add(self, x: np.ndarray, seg: manifest.Segment, start_s: float) -> None:
        self.lines_kept.add(seg.line)
        self.X.append(x.reshape(-1).astype(np.float32))
        self.y.append(seg.activity)
        self.participant.append(seg.participant)
        self.recording.append(seg.recording)
        self.start_s.append(start_s)

    def too_short(self, seg: manifest.Segment) -> None:
        self.dropped["segment shorter than one window (segments)"] += 1
        self.short_lines.append(seg.line)

    def __len__(self) -> int:
        return len(self.y)


@dataclass
class IngestResult:
    """What ``execute`` produced."""

    wearable: Path
    camera: Path
    windows: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, dict[str, int]] = field(default_factory=dict)


def _source(paths: Paths, seg: manifest.Segment) -> Path:
    target = paths.raw / seg.recording
    if seg.modality == "wearable" and seg.format == "e4":
        return e4.acc_file(target)
    return target


def _segments(cfg: IngestConfig, paths: Paths) -> list[manifest.Segment]:
    return manifest.read(paths.manifest, paths.raw, cfg.activities, cfg.default_fps, cfg.allow_outside_raw)


def spec(settings: Settings, paths: Paths) -> stages.StageSpec:
    """Inputs: the manifest and every recording it names (ACC.csv and CSV files, pose folders and files)."""
    segs = _segments(settings.ingest, paths)
    sources = list(dict.fromkeys(_source(paths, s) for s in segs))
    return stages.StageSpec(
        # permission to read outside data/raw changes no window: not a reason to re-run
        config={k: v for k, v in config.to_dict(settings.ingest).items() if k != "allow_outside_raw"},
        inputs=[paths.manifest, *sources],
        outputs=[paths.wearable_h5, paths.camera_h5],
        table="ingest",
    )


def execute(settings: Settings, paths: Paths) -> IngestResult:
    """Window every manifest segment and write both datasets atomically."""
    cfg = settings.ingest
    segs = _segments(cfg, paths)
    by_rec: dict[str, list[manifest.Segment]] = {}
    for s in segs:
        by_rec.setdefault(s.recording, []).append(s)
    out = {
        "wearable": Windows("wearable", WEARABLE_WINDOW_SAMPLES * 3),
        "camera": Windows("camera", CAMERA_WINDOW_FRAMES * COCO_JOINTS * 2),
    }
    with progress() as bar:
        task = bar.add_task("ingest: reading", total=len(by_rec), status="")
        for rec, rec_segs in by_rec.items():
            bar.update(task, status=rec)
            w = out[rec_segs[0].modality]
            src = _source(paths, rec_segs[0])
            w.sources[rec] = stages.file_hash(src)
            if w.modality == "wearable":
                _wearable(cfg, paths, src, rec_segs, w)
            else:
                _camera(cfg, paths, src, rec_segs, w)
            bar.update(task, advance=1)
    for w in out.values():
        _write(paths.wearable_h5 if w.modality == "wearable" else paths.camera_h5, w, cfg)
    report.print_summary(out, cfg.activities)
    for w in out.values():
        # what train-ar will not train (its [ar] modalities) needs no warning of missing classes
        _warn_gaps(w, [s for s in segs if s.modality == w.modality], cfg, paths,
                   trained=w.modality in settings.ar.modalities)
    return IngestResult(
        paths.wearable_h5,
        paths.camera_h5,
        windows={m: len(w) for m, w in out.items()},
        dropped={m: dict(w.dropped) for m, w in out.items()},
    )


STAGE = stages.Stage("ingest", spec, execute)


def _lines(lines: list[int]) -> str:
    return ", ".join(map(str, sorted(lines)[:20])) + (", ..." if len(lines) > 20 else "")


def _warn_gaps(w: Windows, segs: list[manifest.Segment], cfg: IngestConfig, paths: Paths, *,
               trained: bool) -> None:
    """Say which of a modality's segments gave no windows, and why, naming their manifest
    lines (a warning where that leaves a participant without windows of an activity, else
    information: the demo loses one of two Iron clips of one person); and, for a modality
    train-ar will train, which activities it lacks that the simulation will need (its
    prediction cache must hold every activity of each modality: train-policy refuses it)."""
    if not segs:
        warn(f"ingest: no {w.modality} windows (the manifest has no {w.modality} rows)")
        return
    if w.short_lines:
        length = (f"{WEARABLE_WINDOW_SAMPLES / WEARABLE_RATE_HZ:g} s" if w.modality == "wearable"
                  else f"{CAMERA_WINDOW_FRAMES} frames")
        warn(f"ingest: {len(w.short_lines)} {w.modality} segment(s) shorter than one window "
             f"({length}) gave no windows: {paths.manifest} lines {_lines(w.short_lines)}")
    emptied = [s for s in segs if s.line not in w.lines_kept and s.line not in w.short_lines]
    if emptied:
        why = ", ".join(k for k in w.dropped if "segment shorter" not in k)
        count = f"all {len(emptied)}" if not len(w) and not w.short_lines else str(len(emptied))
        have = set(zip(w.participant, w.y, strict=True))
        say = warn if any((s.participant, s.activity) not in have for s in emptied) else info
        say(f"ingest: {count} {w.modality} segment(s) gave no windows, every window dropped ({why}; "
            f"see the table above): {paths.manifest} lines {_lines([s.line for s in emptied])}")
    if len(w) and trained:
        have = set(w.y)
        lacking = [a for k, a in enumerate(cfg.activities) if k not in have]
        if lacking:
            warn(f"ingest: no {w.modality} windows of {', '.join(lacking)}: train-ar trains without "
                 f"{'it' if len(lacking) == 1 else 'them'}, and train-policy refuses a prediction cache "
                 f"that lacks an activity; add {w.modality} recordings of {', '.join(lacking)}, or "
                 f"leave {w.modality} out with [ar] modalities")


def _check_end(cfg: IngestConfig, paths: Paths, seg: manifest.Segment, duration_s: float) -> None:
    if seg.end_s is not None and seg.end_s > duration_s + cfg.end_tolerance_s:
        raise InputError(
            f"{seg.where(paths.manifest)}: expected end_s within recording {seg.recording!r} "
            f"({duration_s:.1f} s long), got {seg.end_s:g}"
        )
    if seg.start_s >= duration_s:
        raise InputError(
            f"{seg.where(paths.manifest)}: expected start_s within recording {seg.recording!r} "
            f"({duration_s:.1f} s long), got {seg.start_s:g}"
        )


def _read_wearable(src: Path, seg: manifest.Segment) -> e4.Accelerometer:
    """The reader the manifest's ``format`` names; each returns g at ``WEARABLE_RATE_HZ``."""
    if seg.format == "csv":
        return accel_csv.read_csv(src, seg.time_unit, seg.rate_hz, seg.accel_unit)
    return e4.read_acc(src)


def _wearable(cfg, paths, src: Path, segs, w: Windows) -> None:
    acc = _read_wearable(src, segs[0])
    xyz = acc.xyz_g
    n = xyz.shape[0]
    for seg in segs:
        _check_end(cfg, paths, seg, n / WEARABLE_RATE_HZ)
        first, stop = segment_bounds(seg.start_s, seg.end_s, WEARABLE_RATE_HZ, n)
        starts = window_starts(first, stop, WEARABLE_WINDOW_SAMPLES, cfg.wearable_stride_samples)
        if not len(starts):
            w.too_short(seg)
        for s in starts:
            w.add(xyz[s : s + WEARABLE_WINDOW_SAMPLES], seg, s / WEARABLE_RATE_HZ)


def _read_camera(src: Path, seg: manifest.Segment, on_bad: str) -> tuple[list[list[np.ndarray]], int, int]:
    """The reader the manifest's ``format`` names; each gives every frame's people as COCO-18."""
    if seg.format == "coco17":
        return coco17.read_recording(src, on_bad)
    return openpose.read_recording(src, on_bad)


def _camera(cfg, paths, src: Path, segs, w: Windows) -> None:
    frames, _, skipped = _read_camera(src, segs[0], cfg.bad_frame)
    if skipped:
        w.dropped["unreadable JSON frames skipped (frames)"] += skipped
    frames = pose.to_isotropic(frames, cfg.unit_coordinates_aspect)
    n = len(frames)
    for seg in segs:
        _check_end(cfg, paths, seg, n / seg.fps)
        max_gap = int(round(cfg.max_gap_s * seg.fps))
        first, stop = segment_bounds(seg.start_s, seg.end_s, seg.fps, n)
        track = pose.select_people(frames[first:stop], cfg.min_joint_confidence, cfg.continuity_max_torso, max_gap)
        norm, usable = pose.normalise(track, max_gap)
        starts = window_starts(0, stop - first, CAMERA_WINDOW_FRAMES, cfg.camera_stride_frames)
        if not len(starts):
            w.too_short(seg)
        for s in starts:
            sl = slice(s, s + CAMERA_WINDOW_FRAMES)
            if 1.0 - usable[sl].mean() > cfg.max_empty_frame_fraction:
                w.dropped["too many frames without a person (windows)"] += 1
                continue
            win = norm[sl]
            if np.isnan(win[..., 0]).mean() > cfg.max_missing_joint_fraction:
                w.dropped["too many missing joints (windows)"] += 1
                continue
            w.add(np.nan_to_num(win, nan=0.0), seg, (first + s) / seg.fps)


def _write(path: Path, w: Windows, cfg: IngestConfig) -> None:
    str_dt = h5py.string_dtype("utf-8")
    X = np.stack(w.X) if w.X else np.zeros((0, w.width), np.float32)
    with atomic.atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.create_dataset("X", data=X, dtype="float32")
            f.create_dataset("y", data=np.asarray(w.y, dtype=np.int64))
            f.create_dataset("participant", data=np.asarray(w.participant, dtype=object), dtype=str_dt)
            f.create_dataset("recording", data=np.asarray(w.recording, dtype=object), dtype=str_dt)
            f.create_dataset("start_s", data=np.asarray(w.start_s, dtype=np.float64))
            f.attrs["activities"] = list(cfg.activities)
            f.attrs["config"] = json.dumps(config.to_dict(cfg), sort_keys=True)
            f.attrs["source_hashes"] = json.dumps(w.sources, sort_keys=True)
            f.attrs["modality"] = w.modality
            f.attrs["dropped"] = json.dumps(dict(w.dropped), sort_keys=True)
