"""OpenPose BODY_25 skeletons of a participant doing each activity, seen by the robot's camera.

A 3D stick figure (torso length 1, neck at the origin, y down, z towards the camera) takes a
pose per mode (seated at a desk typing, standing with the phone at the ear, ...), moves
(typing jitter, an ironing sweep, gestures), turns (yaw), and is projected orthographically
into a 640x480 image at a scale set by the distance (1.5 m or 2.5 m). OpenPose's quirks are
then applied: jitter, missed joints (0, 0, 0), empty frames, a second person in some frames.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import signals

WIDTH_PX, HEIGHT_PX = 640, 480
TORSO_PX_AT_1M = 190.0
"""Neck-to-hip length in pixels of a person 1 m from Pepper's head camera."""

# COCO-18 joint order
NOSE, NECK, RSH, REL, RWR, LSH, LEL, LWR, RHIP, RKN, RAN, LHIP, LKN, LAN, REYE, LEYE, REAR, LEAR = range(18)
LEGS = [RKN, RAN, LKN, LAN]

# wrist / elbow targets (x sign: -1 = the figure's right side on the image's left)
ARMS = {
    "down": ((1.05, 0.55, 0.0), (1.0, 1.05, 0.05)),
    "desk": ((1.05, 0.50, 0.20), (0.55, 0.65, 0.60)),
    "ear": ((1.15, 0.35, 0.25), (0.45, -0.35, 0.10)),
    "front": ((1.05, 0.45, 0.30), (0.45, 0.35, 0.50)),
    "lap": ((1.05, 0.55, 0.10), (0.50, 0.95, 0.35)),
    "counter": ((1.05, 0.50, 0.25), (0.70, 0.70, 0.55)),
    "mouth": ((1.10, 0.40, 0.30), (0.20, -0.25, 0.25)),
    "sweep": ((1.10, 0.50, 0.25), (0.80, 0.80, 0.55)),
    "board": ((1.00, 0.60, 0.25), (0.35, 1.00, 0.50)),
    "gesture": ((1.05, 0.45, 0.25), (0.80, 0.45, 0.40)),
}


@dataclass(frozen=True)
class Pose:
    seated: bool
    dominant: str
    other: str
    motion: float = 0.0
    """Wrist movement amplitude (torso units): bursts of reaching or gesturing."""
    sweep: float = 0.0
    """Periodic horizontal sweep amplitude of the dominant wrist (ironing)."""
    jitter: float = 0.0
    """Fine fast wrist movement (typing)."""
    head_turn: float = 0.0
    """How far the head turns back and forth (radians)."""
    yaw_spread: float = 0.15
    """How much the body turns during the activity (radians)."""


POSES: dict[str, list[tuple[float, Pose]]] = {
    "PC": [(0.8, Pose(True, "desk", "desk", motion=0.04, jitter=0.04)), (0.2, Pose(True, "desk", "lap", motion=0.02))],
    "Phone": [(0.95, Pose(False, "ear", "down", motion=0.03, head_turn=0.2)), (0.05, Pose(False, "front", "down", motion=0.05))],
    "TV": [(0.92, Pose(True, "lap", "lap", motion=0.01)), (0.08, Pose(True, "front", "lap", motion=0.03))],
    "Coffee": [(0.93, Pose(False, "counter", "counter", motion=0.22, yaw_spread=0.45)), (0.07, Pose(False, "mouth", "counter", motion=0.04))],
    "Iron": [(0.85, Pose(False, "sweep", "board", sweep=0.5, motion=0.05)), (0.15, Pose(False, "board", "board", motion=0.15))],
    "Couch": [(0.9, Pose(True, "gesture", "lap", motion=0.3, head_turn=0.5, yaw_spread=0.3)), (0.1, Pose(True, "lap", "lap", motion=0.02, head_turn=0.3))],
}


@dataclass(frozen=True)
class Body:
    left_handed: bool
    shoulder: float
    arm: float
    leg: float
    tempo: float
    amplitude: float


def body(rng: np.random.Generator, left_handed: bool) -> Body:
    return Body(left_handed, rng.uniform(0.85, 1.15), rng.uniform(0.9, 1.1), rng.uniform(0.9, 1.1),
                float(np.exp(rng.normal(0, 0.12))), float(np.exp(rng.normal(0, 0.25))))


def _skeleton(p: Pose, b: Body) -> np.ndarray:
    """(18, 3) rest pose for one mode."""
    j = np.zeros((18, 3))
    sw = 0.4 * b.shoulder
    j[NOSE] = (0, -0.45, 0.1)
    j[REYE], j[LEYE] = (-0.08, -0.52, 0.08), (0.08, -0.52, 0.08)
    j[REAR], j[LEAR] = (-0.17, -0.48, -0.02), (0.17, -0.48, -0.02)
    j[RSH], j[LSH] = (-sw, 0.02, 0), (sw, 0.02, 0)
    j[RHIP], j[LHIP] = (-0.22, 1.0, 0), (0.22, 1.0, 0)
    if p.seated:
        j[RKN], j[LKN] = (-0.24, 1.05, 0.5 * b.leg), (0.24, 1.05, 0.5 * b.leg)
        j[RAN], j[LAN] = (-0.24, 1.05 + 0.55 * b.leg, 0.55 * b.leg), (0.24, 1.05 + 0.55 * b.leg, 0.55 * b.leg)
    else:
        j[RKN], j[LKN] = (-0.22, 1.0 + 0.55 * b.leg, 0), (0.22, 1.0 + 0.55 * b.leg, 0)
        j[RAN], j[LAN] = (-0.22, 1.0 + 1.1 * b.leg, 0), (0.22, 1.0 + 1.1 * b.leg, 0)
    dom, oth = (LEL, LWR, +1), (REL, RWR, -1)
    if not b.left_handed:
        dom, oth = oth, dom
    for (el, wr, side), arm in ((dom, p.dominant), (oth, p.other)):
        (ex, ey, ez), (wx, wy, wz) = ARMS[arm]
        j[el] = (side * sw * ex, ey * b.arm, ez * b.arm)
        j[wr] = (side * sw * wx, wy * b.arm, wz * b.arm)
    return j


def clip(rng: np.random.Generator, n: int, name: str, b: Body, fps: float) -> tuple[np.ndarray, bool]:
    """(n, 18, 3) figure coordinates over one clip, and whether the figure is seated."""
    weights, poses = zip(*POSES[name], strict=False)
    seq = signals.bouts(rng, n, list(poses), list(weights), 8.0 * fps, int(2 * fps))
    rest = np.zeros((n, 18, 3))
    sweep = np.zeros(n)
    jitter = np.zeros(n)
    motion = np.zeros(n)
    turn = np.zeros(n)
    spread = np.zeros(n)
    for lo, hi, p in seq:
        rest[lo:hi] = _skeleton(p, b)
        sweep[lo:hi], jitter[lo:hi], motion[lo:hi] = p.sweep, p.jitter, p.motion
        turn[lo:hi], spread[lo:hi] = p.head_turn, p.yaw_spread
    rest = signals.lowpass(rest, 0.3 * fps)
    for arr in (sweep, jitter, motion, turn, spread):
        arr[:] = signals.lowpass(arr[:, None], 0.3 * fps)[:, 0]
    t = np.arange(n) / fps
    wr = LWR if b.left_handed else RWR
    el = LEL if b.left_handed else REL
    moves = np.zeros((n, 18, 3))
    phase = 2 * np.pi * 0.7 * b.tempo * t + rng.uniform(0, 2 * np.pi)
    moves[:, wr, 0] += b.amplitude * sweep * np.sin(phase)
    moves[:, wr, 2] += 0.3 * b.amplitude * sweep * np.cos(phase)
    for w in (RWR, LWR):
        moves[:, w] += b.amplitude * motion[:, None] * signals.bursts(rng, n, 0.5 * b.tempo / fps, 0.3 * fps, 3)
        moves[:, w] += jitter[:, None] * signals.smooth_noise(rng, n, 3, 0.05 * fps)
    moves[:, el] += 0.5 * moves[:, wr]
    pos = rest + moves
    # head: nose, eyes and ears turn together about the neck
    head_yaw = turn * np.sin(2 * np.pi * 0.08 * t + rng.uniform(0, 6.3)) + 0.1 * signals.smooth_noise(rng, n, 1, 2 * fps)[:, 0]
    for k in (NOSE, REYE, LEYE, REAR, LEAR):
        x, z = pos[:, k, 0].copy(), pos[:, k, 2].copy()
        pos[:, k, 0] = x * np.cos(head_yaw) + z * np.sin(head_yaw)
        pos[:, k, 2] = -x * np.sin(head_yaw) + z * np.cos(head_yaw)
    yaw = rng.uniform(-0.5, 0.5) + spread * signals.smooth_noise(rng, n, 1, 3 * fps)[:, 0]
    x, z = pos[..., 0].copy(), pos[..., 2].copy()
    pos[..., 0] = x * np.cos(yaw)[:, None] + z * np.sin(yaw)[:, None]
    pos[..., 2] = -x * np.sin(yaw)[:, None] + z * np.cos(yaw)[:, None]
    pos += 0.03 * signals.smooth_noise(rng, n, 3, 2 * fps)[:, None, :]  # sway
    return pos, bool(seq[0][2].seated)


def to_pixels(rng: np.random.Generator, pos: np.ndarray, distance_m: float, seated: bool, jitter_px: float) -> np.ndarray:
    """(n, 18, 2) pixel coordinates of the figure at ``distance_m`` from the camera."""
    n = len(pos)
    torso = TORSO_PX_AT_1M / distance_m * rng.uniform(0.9, 1.1)
    neck = np.array([WIDTH_PX / 2 + rng.uniform(-80, 80), (200.0 if seated else 150.0) + rng.uniform(-15, 15)])
    neck = neck + 4.0 * signals.smooth_noise(rng, n, 2, 20)  # the robot's head moves a little
    px = neck[:, None, :] + torso * pos[..., :2]
    return px + rng.normal(0, jitter_px * (1.0 + 0.3 * (distance_m - 1.5)), px.shape)


def keypoints(rng: np.random.Generator, px: np.ndarray, occlude_legs: bool, missing: float) -> np.ndarray:
    """(n, 18, 3) x, y, confidence with OpenPose's misses: 0, 0, 0 for a joint it did not find."""
    n = len(px)
    conf = np.clip(rng.normal(0.75, 0.12, (n, 18)), 0.1, 0.98)
    gone = rng.random((n, 18)) < missing
    if occlude_legs:  # behind the desk
        gone[:, LEGS] |= rng.random((n, len(LEGS))) < 0.85
    outside = (px[..., 0] < 0) | (px[..., 0] >= WIDTH_PX) | (px[..., 1] < 0) | (px[..., 1] >= HEIGHT_PX)
    gone |= outside
    kp = np.concatenate([px, conf[..., None]], axis=-1)
    kp[gone] = 0.0
    return kp


COCO18_TO_BODY25 = [0, 1, 2, 3, 4, 5, 6, 7, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18]


def body25(kp: np.ndarray) -> np.ndarray:
    """(18, 3) COCO -> (25, 3) BODY_25: MidHip between the hips, feet near the ankles."""
    out = np.zeros((25, 3))
    out[COCO18_TO_BODY25] = kp
    hips = kp[[RHIP, LHIP]]
    if (hips[:, 2] > 0).all():
        out[8] = (hips[0, 0] + hips[1, 0]) / 2, (hips[0, 1] + hips[1, 1]) / 2, hips[:, 2].min()
    for ank, feet in ((LAN, (19, 20, 21)), (RAN, (22, 23, 24))):
        if kp[ank, 2] > 0:
            for f, dx in zip(feet, (8.0, 14.0, -3.0), strict=False):
                out[f] = kp[ank, 0] + dx, kp[ank, 1] + 6.0, kp[ank, 2] * 0.8
    return out


def frame_json(people: list[np.ndarray], unit_scale: bool, old_writer: bool) -> str:
    """One frame as OpenPose 1.3 writes it (or as tf-pose's 1.2 look-alike does)."""
    ps = []
    for kp in people:
        kp = kp.copy()
        if unit_scale:  # --keypoint_scale 3
            kp[:, 0] /= WIDTH_PX
            kp[:, 1] /= HEIGHT_PX
        flat = np.round(kp.reshape(-1), 6 if unit_scale else 3).tolist()
        person = {"pose_keypoints_2d": flat}
        if not old_writer:
            person = {"person_id": [-1], **person, "face_keypoints_2d": [], "hand_left_keypoints_2d": [],
                      "hand_right_keypoints_2d": [], "pose_keypoints_3d": [], "face_keypoints_3d": [],
                      "hand_left_keypoints_3d": [], "hand_right_keypoints_3d": []}
        ps.append(person)
    if old_writer:
        return json.dumps({"version": 1.2, "people": ps, "face_keypoints": [], "hand_keypoints": []})
    return json.dumps({"version": 1.3, "people": ps})


def write_clip(folder: Path, stem: str, frames: list[list[np.ndarray]], *, unit_scale: bool, old_writer: bool, frame_folders: bool) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for i, people in enumerate(frames):
        name = f"{stem}_{i:012d}_keypoints.json"
        target = folder / name
        if frame_folders:  # some exports wrap each frame in a folder named like the file
            target.mkdir(exist_ok=True)
            target = target / name
        target.write_text(frame_json([body25(p) for p in people], unit_scale, old_writer), encoding="utf-8")
