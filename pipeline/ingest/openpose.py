"""OpenPose ``--write_json`` folders: one ``*_keypoints.json`` per frame, BODY_25 or COCO-18."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
from approach_rl.console import warn
from approach_rl.errors import InputError

from .config import COCO_JOINTS
from .pose import bad_json, check_keypoints, frame_count, warn_if_sparse

BODY25_TO_COCO18 = np.array([0, 1, 2, 3, 4, 5, 6, 7, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18])
"""COCO-18 joint i is BODY_25 joint BODY25_TO_COCO18[i] (BODY_25 adds MidHip=8 and six foot points)."""

_FRAME = re.compile(r"(\d+)_keypoints\.json$", re.IGNORECASE)


def frame_files(folder: Path) -> list[tuple[int, Path]]:
    """``(frame number, file)`` sorted by frame number, found recursively.

    A frame is a file named ``*_<frame>_keypoints.json``, or any ``.json`` file inside a folder
    so named (some exports wrap each frame in a folder whose name ends in ``.json``).
    """
    found: dict[int, Path] = {}
    for p in folder.rglob("*.json"):
        if not p.is_file():
            continue
        m = _FRAME.search(p.name)
        if m is None:
            m = next((_FRAME.search(a.name) for a in p.parents if _FRAME.search(a.name)), None)
            if m is None:
                continue
        n = int(m.group(1))
        if n in found:
            raise InputError(f"{p}: expected one file per frame, got frame {n} twice (also {found[n]})")
        found[n] = p
    return sorted(found.items())


def read_frame(path: Path, on_bad: str = "error") -> list[np.ndarray] | None:
    """The people in one frame, each an (18, 3) COCO array of x, y, confidence.

    Returns ``None`` for an unreadable frame skipped under ``on_bad="skip"``.
    """
    try:
        with open(path, "rb") as f:
            doc = json.loads(f.read())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        msg = bad_json(path, "OpenPose JSON", exc)
        if on_bad == "skip":
            warn(msg + "; frame skipped")
            return None
        raise InputError(msg) from None
    if not isinstance(doc, dict) or not isinstance(doc.get("people"), list):
        raise InputError(f"{path}: expected an OpenPose frame with a \"people\" list, got {type(doc).__name__} without one")
    people = []
    for i, person in enumerate(doc["people"]):
        kp = person.get("pose_keypoints_2d") if isinstance(person, dict) else None
        if not isinstance(kp, list):
            raise InputError(f"{path}: person {i}: expected pose_keypoints_2d, got none")
        if len(kp) == 0:
            continue
        try:
            arr = np.asarray(kp, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(f"{path}: person {i}: expected numbers in pose_keypoints_2d") from None
        check_keypoints(f"{path}: person {i}: pose_keypoints_2d:", arr)
        if arr.size == 75:
            arr = arr.reshape(25, 3)[BODY25_TO_COCO18]
        elif arr.size == 3 * COCO_JOINTS:
            arr = arr.reshape(COCO_JOINTS, 3)
        else:
            raise InputError(
                f"{path}: person {i}: expected 75 (BODY_25) or 54 (COCO-18) numbers in "
                f"pose_keypoints_2d, got {arr.size}"
            )
        people.append(arr)
    return people


def read_recording(folder: Path, on_bad: str = "error") -> tuple[list[list[np.ndarray]], int, int]:
    """Frames indexed by frame number (missing numbers are empty frames), the number of frame
    files, and the number of unreadable frames skipped."""
    files = frame_files(folder)
    if not files:
        raise InputError(f"{folder}: expected OpenPose frame files *_keypoints.json, got none")
    n_frames = frame_count(str(folder), files[-1][0])
    warn_if_sparse(str(folder), files[0][0], files[-1][0], len(files))
    frames: list[list[np.ndarray]] = [[] for _ in range(n_frames)]
    skipped = 0
    for n, p in files:
        people = read_frame(p, on_bad)
        if people is None:
            skipped += 1
        else:
            frames[n] = people
    return frames, len(files), skipped
