"""``manifest.csv``: one row per labelled segment of a recording (docs/data.md)."""

from __future__ import annotations

import csv
import difflib
from dataclasses import dataclass
from pathlib import Path

from approach_rl.errors import InputError, MissingArtifactError, finite_number, reads_text
from approach_rl.paths import contained

from .accel_csv import SECONDS_PER
from .e4 import acc_file

COLUMNS = ("recording", "modality", "participant", "activity", "start_s", "end_s", "fps")
MODALITIES = ("wearable", "camera")
OPTIONAL = ("format", "time_unit", "rate_hz", "accel_unit")
"""Optional columns after the seven above, in any order; a manifest without them reads as before."""
FORMATS = ("e4", "csv")
CAMERA_FORMATS = ("openpose", "coco17")
TIME_UNITS = tuple(SECONDS_PER)
ACCEL_UNITS = ("g", "m/s^2")


@dataclass(frozen=True)
class Segment:
    """One manifest row, validated. Bounds are seconds from the recording's start."""

    line: int
    recording: str
    modality: str
    participant: str
    activity: int
    start_s: float
    end_s: float | None
    fps: float
    format: str = "e4"
    """Reader: wearable ``e4`` (ACC.csv) or ``csv`` (generic CSV, options below), camera
    ``openpose`` or ``coco17`` (MMPose, YOLO-pose, COCO annotations); docs/data.md."""
    time_unit: str = ""
    rate_hz: float | None = None
    accel_unit: str = ""

    def options(self) -> tuple:
        """What one recording's rows must share: its reader's options, and a camera's frame rate
        (which turns its seconds into frames: two rates would put frames under two labels)."""
        return (self.format, self.time_unit, self.rate_hz, self.accel_unit,
                self.fps if self.modality == "camera" else None)

    def where(self, manifest: Path) -> str:
        return f"{manifest}:{self.line}"


@reads_text
def read(path: Path, raw_root: Path, activities: tuple[str, ...], default_fps: float,
         allow_outside_raw: bool = False) -> list[Segment]:
    """Parse and validate the manifest: every problem stops with ``file:line: expected ...``.

    Every recording, and every file in it that is a symbolic link, must resolve inside
    ``raw_root`` unless ``allow_outside_raw``: a manifest from someone else must not make
    ingest read (and store windows of) files elsewhere on the machine."""
    path = Path(path)
    if not path.exists():
        raise MissingArtifactError(
            f"{path} not found: write one (docs/data.md) or run `approach-rl synth` first"
        )
    if not allow_outside_raw:
        contained(str(path), path, Path(raw_root).resolve(), "the manifest")
    text = path.read_text(encoding="utf-8-sig")
    rows = list(csv.reader(text.splitlines()))
    if not rows or not any(c.strip() for c in rows[0]):
        raise InputError(f"{path}:1: expected the header {','.join(COLUMNS)}, got an empty file")
    header = [c.strip().lower() for c in rows[0]]
    extra = header[len(COLUMNS):]
    if tuple(header[: len(COLUMNS)]) != COLUMNS or len(set(extra)) != len(extra) or set(extra) - set(OPTIONAL):
        raise InputError(
            f"{path}:1: expected the header {','.join(COLUMNS)} (then optionally any of "
            f"{', '.join(OPTIONAL)}), got {','.join(rows[0])}{_header_slip(rows[0])}"
        )
    lookup = {a.lower(): i for i, a in enumerate(activities)}
    segments: list[Segment] = []
    seen: dict[tuple[int, int], tuple[str, int]] = {}  # each file read, and how its first row wrote it
    recordings: set[str] = set()
    for lineno, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(header):
            fill = (f" (a row leaves an optional column empty with a comma: {len(header) - 1} commas a row)"
                    if extra and len(row) < len(header) else "")
            raise InputError(f"{path}:{lineno}: expected {len(header)} fields, got {len(row)}{fill}")
        row = [c.strip() for c in row]
        opts = dict(zip(extra, row[len(COLUMNS):], strict=True))
        seg = _row(path, lineno, row[: len(COLUMNS)], opts, raw_root, lookup, activities, default_fps)
        if seg.recording not in recordings:  # a recording's rows share these checks
            recordings.add(seg.recording)
            if not allow_outside_raw:
                contained(seg.where(path), Path(raw_root) / seg.recording, Path(raw_root).resolve())
            # one file under two spellings (e4, ./e4/, e4/ACC.csv) would escape the checks below,
            # which group rows by recording: its samples would get two labels or two participants
            source = _source(Path(raw_root), seg)
            st = source.stat()
            # by device and inode: links (git-annex, DVC), hard links and a case-insensitive
            # disk's other spellings all name one file
            first, first_line = seen.setdefault((st.st_dev, st.st_ino), (seg.recording, lineno))
            if first != seg.recording:
                raise InputError(f"{path}:{lineno}: expected recording {seg.recording!r} to be written "
                                 f"{first!r} as on line {first_line}: both name {source}")
        segments.append(seg)
    if not segments:
        raise InputError(f"{path}:2: expected at least one segment row, got none")
    _check_consistency(path, segments)
    return segments


def _header_slip(header: list[str]) -> str:
    """The likely slip behind a wrong header, for its error: a spreadsheet's separator, or a
    comma at the end of every line."""
    if len(header) == 1 and ";" in header[0]:
        return " (the columns are separated by ';': save the manifest as CSV with commas)"
    if len(header) > 1 and not header[-1].strip():
        return " (a comma ends the line: remove it, or it reads as an empty column)"
    return ""


def _source(raw_root: Path, seg: Segment) -> Path:
    """The file or folder a row reads, links resolved: an E4 folder and its ACC.csv are one
    recording."""
    target = raw_root / seg.recording
    if seg.modality == "wearable" and seg.format == "e4":
        target = acc_file(target)
    return target.resolve()


def _row(path, lineno, row, opts, raw_root, lookup, activities, default_fps) -> Segment:
    rec, modality, participant, activity, start, end, fps = row
    where = f"{path}:{lineno}"
    if not rec:
        raise InputError(f"{where}: expected a recording path, got an empty field")
    modality = modality.lower()
    if modality not in MODALITIES:
        raise InputError(f"{where}: expected modality wearable or camera, got {modality!r}")
    if not participant:
        raise InputError(f"{where}: expected a participant id, got an empty field")
    if activity.lower() not in lookup:
        raise InputError(f"{where}: expected an activity in {', '.join(activities)}, got {activity!r}")
    start_s = finite_number(where, "start_s", start) if start else 0.0
    end_s = finite_number(where, "end_s", end) if end else None
    if start_s < 0:
        raise InputError(f"{where}: expected start_s >= 0, got {start_s}")
    if end_s is not None and end_s <= start_s:
        raise InputError(f"{where}: expected end_s > start_s, got {start_s} .. {end_s}")
    rate = finite_number(where, "fps", fps) if fps else default_fps
    if rate <= 0:
        raise InputError(f"{where}: expected fps > 0, got {rate}")
    fmt, time_unit, rate_hz, accel_unit = _options(where, modality, opts)
    target = raw_root / rec
    if modality == "wearable" and fmt == "csv":
        if not target.is_file():
            raise InputError(f"{where}: expected an accelerometer CSV file (format csv), got "
                             f"{_instead(target, rec, want='file')}")
    elif modality == "wearable":
        if not acc_file(target).is_file():
            raise InputError(f"{where}: expected an E4 export folder holding ACC.csv, got {_instead(target, rec)}")
    elif fmt == "coco17":
        if not target.exists():
            raise InputError(f"{where}: expected a COCO-17 keypoint JSON file or a folder of per-frame JSON "
                             f"files (format coco17), got {_instead(target, rec)}")
    elif not target.is_dir():
        raise InputError(f"{where}: expected an OpenPose --write_json folder, got {_instead(target, rec)}")
    return Segment(lineno, rec, modality, participant, lookup[activity.lower()], start_s, end_s, rate,
                   fmt, time_unit, rate_hz, accel_unit)


def _instead(target: Path, rec: str, want: str = "folder") -> str:
    """What stands at a row's ``recording`` path instead of what the row needs (``want``: a
    folder or a file), with the likely slip: Windows separators, a near-miss name, a
    file where a folder was due or a folder where a file was, ACC.csv's case."""
    if not target.exists():
        if "\\" in rec:
            return f"no {target} (write / between folders, not \\)"
        siblings = [p.name for p in target.parent.iterdir()] if target.parent.is_dir() else []
        close = difflib.get_close_matches(target.name, siblings, n=1)
        return f"no {target}" + (f" (did you mean {close[0]!r}?)" if close else "")
    if target.is_file():
        return f"the file {target}: point recording at the folder holding it"
    if want == "file":
        return f"the folder {target}: point recording at the CSV file in it"
    acc = [p.name for p in target.iterdir() if p.name.lower() == "acc.csv"]
    return f"{target} holding no ACC.csv" + (f" (it holds {acc[0]}: rename it ACC.csv)" if acc else "")


def _options(where: str, modality: str, opts: dict[str, str]) -> tuple[str, str, float | None, str]:
    """The reader and its options. Units are never guessed: a wrong one (ms read as s, m/s^2 read as
    g) would give plausible-looking but wrong windows, so a CSV row must say them."""
    fmt = opts.get("format", "").lower() or "e4"
    time_unit = opts.get("time_unit", "").lower()
    accel_unit = opts.get("accel_unit", "").lower().replace("m/s2", "m/s^2")
    rate_text = opts.get("rate_hz", "")
    if modality == "camera":
        fmt = opts.get("format", "").lower() or "openpose"
        bad = [f"{k} {v!r}" for k, v in opts.items() if v and (k != "format" or fmt not in CAMERA_FORMATS)]
        if bad:
            raise InputError(f"{where}: expected format, time_unit, rate_hz and accel_unit empty on a camera row "
                             f"(they describe wearable CSV files), or format {' or '.join(CAMERA_FORMATS)}; "
                             f"got {', '.join(bad)}")
        return fmt, "", None, ""
    if fmt not in FORMATS:
        raise InputError(f"{where}: expected format {' or '.join(FORMATS)}, got {fmt!r}")
    if fmt == "e4":
        if time_unit or rate_text or accel_unit:
            raise InputError(f"{where}: expected time_unit, rate_hz and accel_unit empty for format e4 "
                             "(ACC.csv states its own rate and unit)")
        return fmt, "", None, ""
    if time_unit and time_unit not in TIME_UNITS:
        raise InputError(f"{where}: expected time_unit {', '.join(TIME_UNITS)} or empty, got {time_unit!r}")
    if accel_unit not in ACCEL_UNITS:
        raise InputError(f"{where}: expected accel_unit g or m/s^2 for format csv, got {accel_unit!r}")
    rate_hz = finite_number(where, "rate_hz", rate_text) if rate_text else None
    if rate_hz is not None and rate_hz <= 0:
        raise InputError(f"{where}: expected rate_hz > 0, got {rate_hz:g}")
    if (rate_hz is None) == (not time_unit):
        raise InputError(f"{where}: expected exactly one of time_unit (the file has a time column) or rate_hz "
                         "(it has none) for format csv")
    return fmt, time_unit, rate_hz, accel_unit


def _check_consistency(path: Path, segments: list[Segment]) -> None:
    """One recording belongs to one participant and one modality; its segments never overlap,
    so that no sample carries two labels."""
    by_rec: dict[str, list[Segment]] = {}
    for s in segments:
        by_rec.setdefault(s.recording, []).append(s)
    for rec, segs in by_rec.items():
        first = segs[0]
        for s in segs[1:]:
            if s.options() != first.options():
                raise InputError(
                    f"{path}:{s.line}: expected recording {rec!r} to keep the format, options and fps of "
                    f"line {first.line}, got different ones"
                )
            if s.participant != first.participant or s.modality != first.modality:
                raise InputError(
                    f"{path}:{s.line}: expected recording {rec!r} to keep participant "
                    f"{first.participant!r} and modality {first.modality} (line {first.line}), "
                    f"got {s.participant!r}, {s.modality}"
                )
        ordered = sorted(segs, key=lambda s: s.start_s)
        for a, b in zip(ordered, ordered[1:], strict=False):
            if a.end_s is None or a.end_s > b.start_s:
                raise InputError(
                    f"{path}:{b.line}: expected segments of {rec!r} not to overlap, "
                    f"got an overlap with line {a.line}"
                )
