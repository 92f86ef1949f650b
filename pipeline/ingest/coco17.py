"""COCO-17 keypoint JSON (MMPose, YOLO-pose, COCO annotation files) as COCO-18 people per frame.

A recording is one JSON file holding a whole clip, or a folder of one JSON file per frame
(docs/data.md, "COCO-17 keypoint JSON"). Each person comes out as the (18, 3) x, y, confidence
array that ``openpose.read_frame`` gives, so everything after reading is shared.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
from approach_rl.console import warn
from approach_rl.errors import InputError

from .pose import NECK, bad_json, check_keypoints, frame_count, warn_if_sparse

COCO17_JOINTS = 17
L_SHOULDER, R_SHOULDER = 5, 6
COCO17_TO_COCO18 = np.array([0, L_SHOULDER, 6, 8, 10, 5, 7, 9, 12, 14, 16, 11, 13, 15, 2, 1, 4, 3])
"""COCO-18 joint i is COCO-17 joint COCO17_TO_COCO18[i], except the neck (COCO-18 joint 1), which
COCO-17 lacks: it is the shoulders' midpoint (the entry here is only a placeholder)."""

WHAT = "COCO-17 keypoint JSON (MMPose, YOLO-pose or a COCO annotation file)"
_NUMBER = re.compile(r"(\d+)\D*$")


def to_coco18(kp: np.ndarray) -> np.ndarray:
    """(17, 3) COCO-17 x, y, confidence -> (18, 3) COCO-18.

    A joint at exactly (0, 0) is missing: ultralytics zeroes the position of every keypoint under
    0.5 confidence but keeps the confidence, and COCO's v = 0 is written 0, 0, 0. The neck takes
    the lower shoulder confidence, so it counts as present exactly when both shoulders do.
    """
    kp = np.array(kp, dtype=np.float64)
    kp[(kp[:, 0] == 0) & (kp[:, 1] == 0), 2] = 0.0
    out = kp[COCO17_TO_COCO18]
    sh = kp[[L_SHOULDER, R_SHOULDER]]
    conf = sh[:, 2].min()
    out[NECK] = (*sh[:, :2].mean(axis=0), conf) if conf > 0 else (0.0, 0.0, 0.0)
    return out


def read_recording(path: Path, on_bad: str = "error") -> tuple[list[list[np.ndarray]], int, int]:
    """Frames of COCO-18 people (missing frame numbers are empty frames), the number of files
    read, and the number of unreadable per-frame files skipped under ``on_bad="skip"``."""
    path = Path(path)
    if path.is_dir():
        return _read_folder(path, on_bad)
    doc = _load(path)
    numbered = _clip(path, doc)
    return _by_number(str(path), numbered), 1, 0


def frame_files(folder: Path) -> list[tuple[int, Path]]:
    """``(frame number, file)`` sorted by number: the last digits in each ``*.json`` name below
    ``folder`` (``frame_000012.json``, ``img 3.json``)."""
    found: dict[int, Path] = {}
    for p in folder.rglob("*.json"):
        if not p.is_file():
            continue
        m = _NUMBER.search(p.stem)
        if m is None:
            raise InputError(f"{p}: expected a frame number in the file name (frame_000012.json), got none")
        n = int(m.group(1))
        if n in found:
            raise InputError(f"{p}: expected one file per frame, got frame {n} twice (also {found[n]})")
        found[n] = p
    return sorted(found.items())


def _read_folder(folder: Path, on_bad: str) -> tuple[list[list[np.ndarray]], int, int]:
    files = frame_files(folder)
    if not files:
        raise InputError(f"{folder}: expected per-frame {WHAT} files *.json, got none")
    numbered, skipped = [], 0
    for n, p in files:
        try:
            doc = _load(p)
        except InputError as exc:  # empty or truncated: what a run killed mid-write leaves
            if on_bad != "skip":
                raise
            warn(f"{exc}; frame skipped")
            skipped += 1
            continue
        if isinstance(doc, dict) and "instance_info" in doc:  # MMPose's demo with --save-predictions
            doc = doc["instance_info"]
        numbered.append((n, _people(f"{p}:", doc)))
    # a skipped first or last file still counts: time 0 and the length do not move
    return _by_number(str(folder), numbered, files[0][0], files[-1][0]), len(files), skipped


def _by_number(where: str, numbered: list[tuple[int, list[np.ndarray]]], first: int | None = None,
               last: int | None = None) -> list[list[np.ndarray]]:
    """Frame i is number ``first + i``: exports count from 0 or from 1 (extracted images, MMPose's
    demo), and either way the first frame is the recording's time 0."""
    numbers = [n for n, _ in numbered]
    first = min(numbers) if first is None else first
    last = max(numbers) if last is None else last
    if first > 1:
        # exports count from 0 or 1; a later first frame is what a script that saves only the
        # frames with a detection leaves, and would shift every manifest time without a word
        warn(f"{where}: its first frame is number {first}, so time 0 of start_s/end_s is that frame, "
             f"not the video's frame 0; if frames without a person were not saved, add empty ones "
             f"(an empty list of instances) for 0-{first - 1} or shift the manifest's times")
    frames: list[list[np.ndarray]] = [[] for _ in range(frame_count(where, last, first))]
    if numbers:
        warn_if_sparse(where, min(numbers), max(numbers), len(numbers))
    for n, people in numbered:
        frames[n - first] = people
    return frames


def _load(path: Path):
    raw = path.read_bytes()
    if not raw.strip():
        raise InputError(f"{path}: expected {WHAT}, got an empty file")
    try:
        return json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(bad_json(path, WHAT, exc)) from None


def _clip(path: Path, doc) -> list[tuple[int, list[np.ndarray]]]:
    """``(frame number, people)`` of a file holding a whole clip."""
    if isinstance(doc, dict) and "images" in doc and "annotations" in doc:
        return _coco(path, doc)
    if isinstance(doc, list) and doc and all(isinstance(f, dict) and "image_id" in f for f in doc):
        # COCO keypoint results (YOLO-pose val(save_json=True), MMPose's CocoMetric): no image
        # list, so an image without a detection is a frame number with no entry (an empty frame)
        return _annotations(path, doc, None)
    if isinstance(doc, dict) and "instance_info" in doc:  # MMPose's demo with --save-predictions
        doc = doc["instance_info"]
    if not isinstance(doc, list) or not doc:
        raise InputError(
            f"{path}: expected {WHAT}: a list of frames ({{frame_id, instances}} or per-frame lists), "
            f"one frame's instances, or {{images, annotations}}, got {_kind(doc)}")
    if all(isinstance(f, dict) and "instances" in f for f in doc):  # MMPoseInferencer, a video
        out, seen = [], {}
        for i, f in enumerate(doc):
            fid = f.get("frame_id")
            if not isinstance(fid, int) or isinstance(fid, bool):
                raise InputError(f"{path}: frame {i}: expected an integer frame_id, got {fid!r}")
            if fid in seen:
                raise InputError(f"{path}: frame {i}: expected one entry per frame_id, got {fid} twice (also frame {seen[fid]})")
            seen[fid] = i
            out.append((fid, _people(f"{path}: frame {i} (frame_id {fid}):", f["instances"])))
        return out
    if all(isinstance(f, list) for f in doc):  # YOLO-pose (or MMPose image) results, one list per frame
        return [(i, _people(f"{path}: frame {i}:", f)) for i, f in enumerate(doc)]
    return [(0, _people(f"{path}:", doc))]  # one frame's instances


def _people(where: str, instances) -> list[np.ndarray]:
    if not isinstance(instances, list):
        raise InputError(f"{where} expected a list of instances, got {_kind(instances)}")
    return [to_coco18(_instance(f"{where} instance {j}:", inst)) for j, inst in enumerate(instances)]


def _instance(where: str, inst) -> np.ndarray:
    """One detected person as (17, 3) x, y, confidence."""
    if not isinstance(inst, dict) or "keypoints" not in inst:
        raise InputError(f"{where} expected an instance with \"keypoints\", got {_kind(inst)}")
    kp = inst["keypoints"]
    if isinstance(kp, dict):  # ultralytics Results.tojson()
        absent = [k for k in ("x", "y", "visible") if k not in kp]
        if absent:
            raise InputError(f"{where} expected \"x\", \"y\" and \"visible\" in keypoints (YOLO-pose), "
                             f"got no {', '.join(map(repr, absent))}")
        cols = [_numbers(where, f"keypoints.{k}", kp[k], 1) for k in ("x", "y", "visible")]
        return np.stack(cols, axis=1)
    if "keypoint_scores" not in inst:
        raise InputError(f"{where} expected \"keypoint_scores\" beside \"keypoints\" (MMPose), got none")
    xy = _numbers(where, "keypoints", kp, 2)
    scores = _numbers(where, "keypoint_scores", inst["keypoint_scores"], 1)
    return np.concatenate([xy, scores[:, None]], axis=1)


def _coco(path: Path, doc: dict) -> list[tuple[int, list[np.ndarray]]]:
    """Image ids are frame numbers; an image's annotations are its people. v = 0 (not labelled) is
    missing; v = 1 (labelled, occluded) and v = 2 have a real position and count as present."""
    images, anns = doc["images"], doc["annotations"]
    for key, val in (("images", images), ("annotations", anns)):
        if not isinstance(val, list):
            raise InputError(f"{path}: expected a list of {key}, got {_kind(val)}")
    ids: dict[int, None] = {}  # ordered, and a lookup per image, not a scan
    for i, im in enumerate(images):
        iid = im.get("id") if isinstance(im, dict) else None
        if not isinstance(iid, int) or isinstance(iid, bool):
            raise InputError(f"{path}: image {i}: expected an integer \"id\", got {iid!r}")
        if iid in ids:
            raise InputError(f"{path}: image {i}: expected distinct image ids, got {iid} twice")
        ids[iid] = None
    if not ids:
        raise InputError(f"{path}: expected at least one image, got none")
    return _annotations(path, anns, list(ids))


def _annotations(path: Path, anns: list, ids: list[int] | None) -> list[tuple[int, list[np.ndarray]]]:
    """Each image's people from COCO keypoint entries (``image_id``, 17 x, y, v triples): the
    annotation file's v is a visibility flag (0 missing), a results list's a confidence. With
    ``ids`` (an annotation file's images) an image_id must be one of them; without, it is a
    results list."""
    people: dict[int, list[np.ndarray]] = {i: [] for i in ids or ()}
    for k, ann in enumerate(anns):
        iid = ann.get("image_id") if isinstance(ann, dict) else None
        where = f"{path}: annotation {k} (image_id {iid}):"
        if ids is not None and iid not in people:
            raise InputError(f"{where} expected an image_id among the images, got {iid!r}")
        if not isinstance(iid, int) or isinstance(iid, bool):
            raise InputError(f"{where} expected an integer image_id, got {iid!r}")
        if "keypoints" not in ann:
            raise InputError(f"{where} expected \"keypoints\" (17 x, y, v), got none")
        kp = _numbers(where, "keypoints", ann["keypoints"], 1, 3 * COCO17_JOINTS).reshape(COCO17_JOINTS, 3)
        if ids is not None:  # an annotation file: v is visibility
            kp[:, 2] = kp[:, 2] > 0
        people.setdefault(iid, []).append(to_coco18(kp))
    return sorted(people.items())


def _numbers(where: str, name: str, value, ndim: int, count: int = COCO17_JOINTS) -> np.ndarray:
    """``value`` as finite floats: ``count`` numbers (ndim 1) or ``count`` [x, y] pairs (ndim 2)."""
    shape = "[x, y] pairs" if ndim == 2 else "numbers"
    try:
        a = np.array(value)
    except ValueError:
        a = None
    if a is None or a.dtype.kind not in "iuf" or a.ndim != ndim or (ndim == 2 and a.shape[1] != 2):
        raise InputError(f"{where} expected {name} as a list of {shape}, got {str(value)[:40]}")
    if len(a) != count:
        what = "COCO-17 keypoints" if count == COCO17_JOINTS else "numbers (17 x, y, v)"
        raise InputError(f"{where} expected {count} {what} in {name}, got {len(a)}")
    if not np.isfinite(a).all():
        raise InputError(f"{where} expected finite numbers in {name}, got {a[~np.isfinite(a)][0]}")
    return check_keypoints(f"{where} {name}:", a.astype(np.float64))


def _kind(value) -> str:
    if isinstance(value, list):
        return "an empty list" if not value else f"a list of {type(value[0]).__name__}"
    if isinstance(value, dict):
        return f"an object with keys {', '.join(list(value)[:5]) or 'none'}"
    return type(value).__name__
