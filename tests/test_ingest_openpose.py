from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from approach_rl.errors import InputError
from approach_rl.ingest import openpose, pose

FIX = Path(__file__).parent / "fixtures" / "openpose"


def _track(folder: str) -> tuple[np.ndarray, np.ndarray]:
    frames, n_files, skipped = openpose.read_recording(FIX / folder)
    assert (n_files, skipped) == (119, 0)
    frames = pose.to_isotropic(frames, 4 / 3)
    track = pose.select_people(frames, 0.05, 1.0, 10)
    return pose.normalise(track, 10)


def test_frame_files_sorted_by_number_with_spaces_and_folders():
    files = openpose.frame_files(FIX / "body25 pixels")
    assert [n for n, _ in files][:3] == [0, 1, 2] and len(files) == 119
    assert files[0][1].name == "cam 01_000000000000_keypoints.json"
    wrapped = openpose.frame_files(FIX / "frame folders")
    assert len(wrapped) == 119 and wrapped[5][1].parent.name == "clip_000000000005_keypoints.json"
    assert 80 not in dict(files)  # the gap stays a gap


def test_body25_mapped_to_coco18_and_coco18_read_as_is():
    b = openpose.read_frame(FIX / "body25 pixels" / "cam 01_000000000000_keypoints.json")
    c = openpose.read_frame(FIX / "coco18 tf-pose" / "tfpose_000000000000_keypoints.json")
    assert len(b) == len(c) == 1 and b[0].shape == c[0].shape == (18, 3)
    np.testing.assert_allclose(b[0], c[0], atol=1e-3)
    assert openpose.read_frame(FIX / "body25 pixels" / "cam 01_000000000010_keypoints.json") == []


@pytest.mark.parametrize("other", ["body25 unit", "frame folders", "coco18 tf-pose"])
def test_every_export_gives_the_same_track(other):
    ref, ref_ok = _track("body25 pixels")
    got, ok = _track(other)
    np.testing.assert_array_equal(ref_ok, ok)
    np.testing.assert_allclose(np.nan_to_num(got), np.nan_to_num(ref), atol=1e-3)


def test_normalised_track_is_neck_centred_and_torso_scaled():
    track, usable = _track("body25 pixels")
    assert track.shape == (120, 18, 2)
    np.testing.assert_allclose(track[0, pose.NECK], 0.0, atol=1e-9)
    hip = (track[0, pose.R_HIP] + track[0, pose.L_HIP]) / 2
    assert np.hypot(*hip) == pytest.approx(1.0, abs=1e-3)
    # short gaps (3 empty frames, the missing frame 80) are interpolated; none is left
    assert usable.all() and not np.isnan(track).any()


def test_second_person_is_not_picked_when_the_first_is_continuous():
    frames, _, _ = openpose.read_recording(FIX / "body25 pixels")
    track = pose.select_people(frames, 0.05, 1.0, 10)
    # frames 40-69 list a more confident stranger first; the track keeps the user near x = 320
    assert np.all(np.abs(track[38:72, pose.NECK, 0][~np.isnan(track[38:72, pose.NECK, 0])] - 340) < 40)
    alone = pose.select_people([frames[45]], 0.05, 1.0, 10)
    assert alone[0, pose.NECK, 0] == pytest.approx(120, abs=1)  # no history: the most confident


def test_fill_gaps_only_short_interior_runs():
    a = np.array([np.nan, 1, np.nan, np.nan, 4, np.nan, np.nan, np.nan, 8, np.nan])
    out = pose.fill_gaps(a[:, None], 2)[:, 0]
    np.testing.assert_allclose(out[1:5], [1, 2, 3, 4])
    assert np.isnan(out[[0, 5, 6, 7, 9]]).all()


def _frame(tmp_path, text: str, name="x_000000000000_keypoints.json") -> Path:
    d = tmp_path / "clip"
    d.mkdir(exist_ok=True)
    (d / name).write_text(text)
    return d / name


@pytest.mark.parametrize(
    "text, match",
    [
        ('{"version": 1.3, "people": [{"pose_keypoints_2d": [1, 2', r"x_000000000000_keypoints.json:1: expected OpenPose JSON, got invalid or truncated JSON"),
        ("", r"expected OpenPose JSON, got invalid or truncated JSON"),
        ('{"version": 1.3}', r'keypoints.json: expected an OpenPose frame with a "people" list'),
        ('{"people": [{"pose_keypoints_2d": [1, 2, 3]}]}', r"person 0: expected 75 \(BODY_25\) or 54 \(COCO-18\) numbers in pose_keypoints_2d, got 3"),
        ('{"people": [{"face_keypoints_2d": []}]}', r"person 0: expected pose_keypoints_2d, got none"),
    ],
)
def test_bad_frames(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        openpose.read_frame(_frame(tmp_path, text))


def test_truncated_frame_skipped_when_asked(tmp_path):
    good = json.dumps({"version": 1.3, "people": []})
    _frame(tmp_path, good)
    _frame(tmp_path, good[:-3], "x_000000000001_keypoints.json")
    with pytest.raises(InputError, match=r"x_000000000001_keypoints.json:1: expected OpenPose JSON"):
        openpose.read_recording(tmp_path / "clip")
    frames, n, skipped = openpose.read_recording(tmp_path / "clip", on_bad="skip")
    assert (len(frames), n, skipped) == (2, 2, 1)


def test_folder_without_frames(tmp_path):
    (tmp_path / "clip").mkdir()
    (tmp_path / "clip" / "notes.txt").write_text("hi")
    with pytest.raises(InputError, match=r"clip: expected OpenPose frame files \*_keypoints.json, got none"):
        openpose.read_recording(tmp_path / "clip")
