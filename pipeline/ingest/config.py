"""The ``[ingest]`` config table."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from approach_rl import ACTIVITIES
from approach_rl.config import Fraction, NonNegFloat, PosFloat, PosInt, check_fields

WEARABLE_RATE_HZ = 32.0
"""E4 accelerometer rate; every recording is resampled to it (the paper's 1024 samples = 32 s)."""
WEARABLE_WINDOW_SAMPLES = 1024
"""Samples per wearable window: 1024 x (x, y, z) = the paper's 3072 inputs."""
CAMERA_WINDOW_FRAMES = 100
"""Frames per camera window: 100 x 18 joints x (x, y) = the paper's 3600 inputs."""
COCO_JOINTS = 18


@dataclass(frozen=True)
class IngestConfig:
    """How raw recordings become fixed-size windows (see docs/data.md for each default's reason)."""

    activities: tuple[str, ...] = ACTIVITIES
    """Activity names, in label order; manifest activities are matched case-insensitively."""
    wearable_stride_samples: PosInt = 256
    """Step between consecutive wearable windows, in 32 Hz samples (256 = 8 s, 75% overlap)."""
    camera_stride_frames: PosInt = 20
    """Step between consecutive camera windows, in frames (20 = 2 s at the demo's 10 fps)."""
    default_fps: PosFloat = 30.0
    """Camera frame rate used when a manifest row leaves ``fps`` empty."""
    max_gap_s: NonNegFloat = 1.0
    """Longest run of missing frames or joints (seconds) filled by linear interpolation."""
    max_empty_frame_fraction: Fraction = 0.2
    """Drop a camera window when more of its frames than this have no usable person after
    interpolation."""
    max_missing_joint_fraction: Fraction = 0.4
    """Drop a camera window when more of its frame x joint entries than this are still missing
    after interpolation (structurally occluded legs behind a desk are about 0.33)."""
    min_joint_confidence: Fraction = 0.05
    """An OpenPose joint with confidence at or below this counts as missing (0 = OpenPose's own
    missing marker; below 0.05 the positions are mostly noise)."""
    continuity_max_torso: NonNegFloat = 1.0
    """With several people in a frame, keep the one whose joints moved least since the previous
    frame, if that mean displacement is under this many torso lengths; else the most confident."""
    unit_coordinates_aspect: PosFloat = 4.0 / 3.0
    """Width / height of the video, used to undo ``--keypoint_scale 3`` (0-1 coordinates) so that
    pixel and 0-1 inputs give the same windows. 4/3 = Pepper's 640x480 head camera."""
    bad_frame: Literal["error", "skip"] = "error"
    """A truncated or invalid per-frame JSON file (OpenPose, or a ``coco17`` folder's frame): stop
    with an error, or skip it as an empty frame with a warning."""
    end_tolerance_s: NonNegFloat = 1.0
    """A manifest ``end_s`` up to this far past a recording's end is clamped; further is an error."""
    allow_outside_raw: bool = False
    """Read manifest recordings that resolve (symbolic links followed) outside the raw folder.
    Off: a manifest from someone else cannot make ingest read other files on this machine."""

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.activities:
            raise ValueError("activities: expected at least one activity")
        if bad := [a for a in self.activities if not a or a != a.strip()]:
            # the manifest's cells are matched as written: "" or " PC" can never match one
            raise ValueError(f"activities: expected names without leading or trailing spaces, got {bad}")
        if len({a.lower() for a in self.activities}) != len(self.activities):
            raise ValueError(f"activities: expected distinct names, got {list(self.activities)}")
