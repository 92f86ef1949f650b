from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from approach_rl import ACTIVITIES
from approach_rl.cli.main import app
from approach_rl.errors import InputError
from approach_rl.ingest import coco17, manifest, openpose, pose
from typer.testing import CliRunner

FIX = Path(__file__).parent / "fixtures" / "coco17"
MAN = "recording,modality,participant,activity,start_s,end_s,fps"
LAYOUTS = ["mmpose video.json", "mmpose demo.json", "mmpose images", "yolo video.json", "yolo frames",
           "coco annotations.json"]
runner = CliRunner()


def _track(frames) -> tuple[np.ndarray, np.ndarray]:
    frames = pose.to_isotropic(frames, 4 / 3)
    return pose.normalise(pose.select_people(frames, 0.05, 1.0, 10), 10)


def test_mapping_and_neck():
    kp = np.zeros((17, 3))
    kp[:, 0], kp[:, 1], kp[:, 2] = np.arange(17) + 1, 100 + np.arange(17), 0.9
    kp[5, 2] = 0.4  # left shoulder
    out = coco17.to_coco18(kp)
    # nose, neck, R shoulder/elbow/wrist, L shoulder/elbow/wrist, R hip/knee/ankle, L hip/knee/ankle, R/L eye, R/L ear
    np.testing.assert_array_equal(out[[0, *range(2, 18)], 0] - 1, [0, 6, 8, 10, 5, 7, 9, 12, 14, 16, 11, 13, 15, 2, 1, 4, 3])
    np.testing.assert_allclose(out[pose.NECK], [6.5, 105.5, 0.4])
    kp[6, :2] = 0  # ultralytics' zeroed keypoint: missing, and so is the neck
    out = coco17.to_coco18(kp)
    assert out[pose.R_SHOULDER, 2] == 0 and tuple(out[pose.NECK]) == (0, 0, 0)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_every_layout_gives_the_openpose_coco18_track(layout):
    ref, ref_ok = _track(openpose.read_recording(FIX / "openpose coco18")[0])
    frames, n_files, skipped = coco17.read_recording(FIX / layout)
    assert len(frames) == 120 and skipped == 0 and n_files == (119 if (FIX / layout).is_dir() else 1)
    assert frames[10] == frames[80] == [] and len(frames[45]) == 2 and len(frames[0]) == 1
    got, ok = _track(frames)
    np.testing.assert_array_equal(ok, ref_ok)
    np.testing.assert_allclose(got, ref, atol=1e-3 if layout.startswith("yolo video") else 1e-12)


def test_missed_joints_are_missing_in_every_layout():
    for layout in LAYOUTS:
        frames, _, _ = coco17.read_recording(FIX / layout)
        person = frames[3][0]  # frame 3 misses the right knee and ankle
        assert (person[[9, 10], 2] <= 0.05).all() and (person[[0, 1, 2, 8, 11], 2] > 0.05).all(), layout


def _manifest(raw: Path, rows: list[str], head: str = MAN) -> None:
    (raw / "manifest.csv").write_text(head + "\n" + "".join(r + "\n" for r in rows))


def _ingest(raw: Path, *extra: str):
    return runner.invoke(app, ["ingest", "--raw-dir", str(raw), "--processed-dir", str(raw.parent / "processed"),
                               "--camera-stride", "10", *extra])


def _camera(raw: Path) -> dict:
    with h5py.File(raw.parent / "processed" / "camera.h5") as f:
        return {k: f[k][:] for k in ("X", "y", "start_s", "participant")} | {
            "sources": json.loads(f.attrs["source_hashes"])}


def test_cli_ingest_coco17_equals_openpose_coco18(tmp_path):
    raw = tmp_path / "coco" / "raw"
    raw.mkdir(parents=True)
    for layout in ("mmpose video.json", "yolo frames", "coco annotations.json", "yolo video.json"):
        (shutil.copytree if (FIX / layout).is_dir() else shutil.copy)(FIX / layout, raw / layout)
    _manifest(raw, ["mmpose video.json,camera,P1,TV,,,10,coco17",
                    "yolo frames,camera,P2,PC,0,11,10,COCO17",
                    "coco annotations.json,camera,P3,Couch,,,10,coco17",
                    "yolo video.json,camera,P4,TV,,,10,coco17"], MAN + ",format")
    res = _ingest(raw)
    assert res.exit_code == 0, res.output
    assert "camera: 11 windows" in res.output  # 3 windows per clip; P2's segment ends at 11 s: 2
    again = _ingest(raw)
    assert again.exit_code == 0 and "ingest: up to date (nothing changed)" in again.output
    got = _camera(raw)
    assert set(got["sources"]) == {"mmpose video.json", "yolo frames", "coco annotations.json", "yolo video.json"}

    # the same people as OpenPose COCO-18 folders, under the old manifest header (no format column)
    ref_raw = tmp_path / "openpose" / "raw"
    for i in range(1, 5):
        shutil.copytree(FIX / "openpose coco18", ref_raw / f"cam {i}")
    _manifest(ref_raw, ["cam 1,camera,P1,TV,,,10", "cam 2,camera,P2,PC,0,11,10", "cam 3,camera,P3,Couch,,,10",
                        "cam 4,camera,P4,TV,,,10"])
    res = _ingest(ref_raw)
    assert res.exit_code == 0, res.output
    ref = _camera(ref_raw)
    assert got["X"].shape == ref["X"].shape == (11, 3600)
    for k in ("y", "start_s", "participant"):
        np.testing.assert_array_equal(got[k], ref[k])
    np.testing.assert_array_equal(got["X"][:8], ref["X"][:8])  # pixel inputs: bit for bit
    np.testing.assert_allclose(got["X"][8:], ref["X"][8:], atol=1e-3)  # YOLO's 0-1 coordinates, 5 decimals


def test_cli_bad_coco17_file_is_one_line_and_writes_nothing(tmp_path):
    raw = tmp_path / "data" / "raw"
    raw.mkdir(parents=True)
    doc = json.loads((FIX / "mmpose video.json").read_text())
    doc[7]["instances"][0]["keypoint_scores"][3] = float("nan")
    (raw / "clip.json").write_text(json.dumps(doc))
    _manifest(raw, ["clip.json,camera,P1,TV,,,10,coco17"], MAN + ",format")
    res = _ingest(raw)
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "clip.json: frame 7 (frame_id 7): instance 0: expected finite numbers in keypoint_scores, got nan" in " ".join(res.output.split())
    assert not (raw.parent / "processed").exists() or not any((raw.parent / "processed").glob("*.h5*"))


def test_truncated_frame_file_skipped_when_asked(tmp_path):
    clip = tmp_path / "frames"
    shutil.copytree(FIX / "yolo frames", clip)
    f = clip / "frame_000050.json"
    f.write_text(f.read_text()[:60])
    with pytest.raises(InputError, match=r"frame_000050.json:5: expected COCO-17 keypoint JSON .*got invalid or truncated JSON \(.* at column \d+\)"):
        coco17.read_recording(clip)
    frames, n, skipped = coco17.read_recording(clip, on_bad="skip")
    assert (len(frames), n, skipped) == (120, 119, 1) and frames[50] == []
    (clip / "frame_000000.json").write_text("")  # a skipped first frame does not move time 0
    frames, n, skipped = coco17.read_recording(clip, on_bad="skip")
    assert (len(frames), skipped) == (120, 2) and frames[0] == [] and len(frames[45]) == 2
    (tmp_path / "whole.json").write_text((FIX / "yolo video.json").read_text()[:-5])
    with pytest.raises(InputError, match=r"whole.json:1: expected COCO-17 .*truncated JSON \(.* at column 79184\)"):
        coco17.read_recording(tmp_path / "whole.json", on_bad="skip")  # a whole clip is never skipped


def _mm(kp=None, **extra) -> dict:
    inst = {"keypoints": [[10.0 + i, 20.0] for i in range(17)] if kp is None else kp, "keypoint_scores": [0.9] * 17}
    return {**inst, **extra}


def _yolo(**kp) -> dict:
    return {"name": "person", "class": 0, "confidence": 0.9,
            "keypoints": {"x": [10.0] * 17, "y": [20.0] * 17, "visible": [0.9] * 17, **kp}}


def _coco(anns, images=None) -> dict:
    return {"images": [{"id": 1, "file_name": "a.png"}] if images is None else images, "annotations": anns}


KP51 = [v for i in range(17) for v in (10.0 + i, 20.0, 2)]


@pytest.mark.parametrize(
    "doc, match",
    [
        ('[{"frame_id": 0, "instances": [', r"x.json:1: expected COCO-17 keypoint JSON .*got invalid or truncated JSON"),
        ("", r"x.json: expected COCO-17 keypoint JSON .*got an empty file"),
        ("  \n", r"got an empty file"),
        ({}, r"x.json: expected COCO-17 keypoint JSON .*got an object with keys none"),
        ([], r"x.json: expected COCO-17 .*got an empty list"),
        ("3", r"x.json: expected COCO-17 .*got int"),
        ([{"frame_id": 0, "instances": [_mm([[1.0, 2.0]] * 133)]}],
         r"x.json: frame 0 \(frame_id 0\): instance 0: expected 17 COCO-17 keypoints in keypoints, got 133"),
        ([{"frame_id": 0, "instances": [_mm([[1.0, 2.0, 0.9]] * 17)]}], r"instance 0: expected keypoints as a list of \[x, y\] pairs"),
        ([{"frame_id": 0, "instances": [{"keypoints": [[1.0, 2.0]] * 17}]}],
         r'instance 0: expected "keypoint_scores" beside "keypoints" \(MMPose\), got none'),
        ([{"frame_id": 0, "instances": [_mm(keypoint_scores=[0.9] * 16)]}], r"expected 17 COCO-17 keypoints in keypoint_scores, got 16"),
        ([{"frame_id": 0, "instances": [_mm(keypoint_scores=["high"] * 17)]}], r"expected keypoint_scores as a list of numbers"),
        ('[{"frame_id": 0, "instances": [{"keypoints": ' + json.dumps([[1.0, 2.0]] * 16 + [[1.0, None]]) + ', "keypoint_scores": ' + json.dumps([1] * 17) + "}]}]",
         r"expected keypoints as a list of \[x, y\] pairs"),
        ('[{"frame_id": 0, "instances": [{"keypoints": ' + json.dumps([[1.0, 2.0]] * 17) + ', "keypoint_scores": [1' + ", 1" * 15 + ', Infinity]}]}]',
         r"frame 0 \(frame_id 0\): instance 0: expected finite numbers in keypoint_scores, got inf"),
        ([{"frame_id": 0, "instances": []}, {"instances": []}], r"x.json: frame 1: expected an integer frame_id, got None"),
        ([{"frame_id": 4, "instances": []}, {"frame_id": 4, "instances": []}], r"frame 1: expected one entry per frame_id, got 4 twice"),
        ([{"frame_id": 0, "instances": {"keypoints": []}}], r"frame 0 \(frame_id 0\): expected a list of instances, got an object"),
        ([[], [_yolo(visible=[0.9] * 16)]], r"x.json: frame 1: instance 0: expected 17 COCO-17 keypoints in keypoints.visible, got 16"),
        ([[_yolo(x=[1.0] * 16 + [float("inf")])]], r"frame 0: instance 0: expected finite numbers in keypoints.x, got inf"),
        ([[{"name": "person", "keypoints": {"x": [1.0] * 17, "y": [1.0] * 17}}]],
         r'frame 0: instance 0: expected "x", "y" and "visible" in keypoints \(YOLO-pose\), got no \'visible\''),
        ([[{"name": "person", "class": 0, "box": {}}]], r'frame 0: instance 0: expected an instance with "keypoints", got an object'),
        (_coco([{"image_id": 1, "keypoints": KP51 + [1, 2, 2]}]),
         r"x.json: annotation 0 \(image_id 1\): expected 51 numbers \(17 x, y, v\) in keypoints, got 54"),
        (_coco([{"image_id": 1, "keypoints": KP51[:-1] + [float("nan")]}]), r"annotation 0 \(image_id 1\): expected finite numbers in keypoints"),
        (_coco([{"image_id": 1, "keypoints": KP51}, {"image_id": 9, "keypoints": KP51}]),
         r"annotation 1 \(image_id 9\): expected an image_id among the images, got 9"),
        (_coco([{"image_id": 1}]), r'annotation 0 \(image_id 1\): expected "keypoints" \(17 x, y, v\), got none'),
        (_coco([], [{"file_name": "a.png"}]), r'x.json: image 0: expected an integer "id", got None'),
        (_coco([], [{"id": 3}, {"id": 3}]), r"image 1: expected distinct image ids, got 3 twice"),
        (_coco([], []), r"x.json: expected at least one image, got none"),
        ({"images": {}, "annotations": []}, r"x.json: expected a list of images, got an object"),
    ],
)
def test_bad_files(tmp_path, doc, match):
    p = tmp_path / "x.json"
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    with pytest.raises(InputError, match=match) as e:
        coco17.read_recording(p)
    assert "\n" not in str(e.value)


def test_bad_folders(tmp_path):
    d = tmp_path / "clip"
    d.mkdir()
    (d / "notes.txt").write_text("hi")
    with pytest.raises(InputError, match=r"clip: expected per-frame COCO-17 keypoint JSON .*files \*.json, got none"):
        coco17.read_recording(d)
    (d / "meta.json").write_text("[]")
    with pytest.raises(InputError, match=r"meta.json: expected a frame number in the file name"):
        coco17.read_recording(d)
    (d / "meta.json").unlink()
    (d / "f_1.json").write_text("[]")
    (d / "sub").mkdir()
    (d / "sub" / "f_001.json").write_text("[]")
    with pytest.raises(InputError, match=r"f_00?1.json: expected one file per frame, got frame 1 twice"):
        coco17.read_recording(d)
    (d / "sub" / "f_001.json").unlink()
    (d / "f_2.json").write_text(json.dumps([[_yolo()]]))  # a whole clip where one frame belongs
    with pytest.raises(InputError, match=r'f_2.json: instance 0: expected an instance with "keypoints", got a list'):
        coco17.read_recording(d)
    (d / "f_2.json").write_text(json.dumps({"meta_info": {}, "instance_info": [_mm()]}))  # MMPose's demo, one image
    frames, n, _ = coco17.read_recording(d)
    assert n == 2 and frames[0] == [] and frames[1][0].shape == (18, 3)


def test_manifest_camera_format(tmp_path):
    (tmp_path / "cam").mkdir()
    (tmp_path / "clip.json").write_text("[]")
    (tmp_path / "e4").mkdir()
    (tmp_path / "e4" / "ACC.csv").write_text("x")
    (tmp_path / "manifest.csv").write_text(
        f"{MAN},format\ncam,camera,P1,TV,,,10,\nclip.json,camera,P2,TV,,,10,COCO17\ncam2,camera,P3,TV,,,,openpose\n"
        .replace("cam2", "cam 2"))
    (tmp_path / "cam 2").mkdir()
    segs = manifest.read(tmp_path / "manifest.csv", tmp_path, ACTIVITIES, 30.0)
    assert [s.format for s in segs] == ["openpose", "coco17", "openpose"]
    old = tmp_path / "old.csv"
    old.write_text(f"{MAN}\ncam,camera,P1,TV,,,10\n")
    assert manifest.read(old, tmp_path, ACTIVITIES, 30.0)[0].format == "openpose"


@pytest.mark.parametrize(
    "head, row, match",
    [
        (",format", "cam,camera,P1,PC,,,,mmpose", r"manifest.csv:2: expected format, .* or format openpose or coco17; got format 'mmpose'"),
        (",format", "cam,camera,P1,PC,,,,e4", r":2: expected format, .*empty on a camera row .*got format 'e4'"),
        (",format,time_unit", "clip.json,camera,P1,PC,,,,coco17,ms", r":2: expected format, .*got time_unit 'ms'"),
        (",format", "e4,wearable,P1,PC,,,,coco17", r":2: expected format e4 or csv, got 'coco17'"),
        (",format", "nope.json,camera,P1,PC,,,,coco17", r":2: expected a COCO-17 keypoint JSON file or a folder .*got no .*nope.json"),
        (",format", "nope,camera,P1,PC,,,,", r":2: expected an OpenPose --write_json folder, got no .*nope"),
    ],
)
def test_bad_manifest_camera_options(tmp_path, head, row, match):
    (tmp_path / "e4").mkdir()
    (tmp_path / "e4" / "ACC.csv").write_text("x")
    (tmp_path / "cam").mkdir()
    (tmp_path / "clip.json").write_text("[]")
    (tmp_path / "manifest.csv").write_text(f"{MAN}{head}\n{row}\n")
    with pytest.raises(InputError, match=match):
        manifest.read(tmp_path / "manifest.csv", tmp_path, ACTIVITIES, 30.0)


def test_one_recording_keeps_its_camera_format(tmp_path):
    (tmp_path / "cam").mkdir()
    (tmp_path / "manifest.csv").write_text(f"{MAN},format\ncam,camera,P1,PC,0,10,,coco17\ncam,camera,P1,TV,10,,,\n")
    with pytest.raises(InputError, match=r"manifest.csv:3: expected recording 'cam' to keep the format"):
        manifest.read(tmp_path / "manifest.csv", tmp_path, ACTIVITIES, 30.0)


def test_keypoints_too_large_or_frames_numbered_by_timestamp_are_one_line(tmp_path):
    from approach_rl.ingest import openpose
    person = [100.0, 200.0, 0.9] * 25
    clip = tmp_path / "clip"
    clip.mkdir()
    for k in range(3):
        (clip / f"{1680686620000 + 100 * k}_keypoints.json").write_text(json.dumps({"people": [{"pose_keypoints_2d": person}]}))
    with pytest.raises(InputError, match=r"clip: expected frame numbers that count frames .* got frame 1,680,686,620,200"):
        openpose.read_recording(clip)
    late = tmp_path / "late"  # a clip exported from frame 36,000 on: frames before it are empty
    late.mkdir()
    for k in range(3):
        (late / f"v_{36000 + k:012d}_keypoints.json").write_text(json.dumps({"people": [{"pose_keypoints_2d": person}]}))
    frames, files, _ = openpose.read_recording(late)
    assert len(frames) == 36003 and files == 3 and frames[36000] and not frames[0]
    bad = tmp_path / "bad"
    bad.mkdir()
    for value, got in (("1e300", "1e+300"), ("Infinity", "inf"), ("NaN", "null or NaN"), ("null", "null or NaN")):
        (bad / "x_000000000000_keypoints.json").write_text(
            '{"people": [{"pose_keypoints_2d": [' + ", ".join(["1.0"] * 74 + [value]) + "]}]}")
        with pytest.raises(InputError, match=r"person 0: pose_keypoints_2d: expected finite keypoint numbers"
                           + rf" .* got {re.escape(got)} \(value 75 of 75\)"):
            openpose.read_recording(bad)


def test_frame_files_named_by_millisecond_timestamps_are_warned_of(tmp_path, monkeypatch):
    said: list[str] = []
    monkeypatch.setattr(pose, "warn", said.append)
    person = [100.0, 200.0, 0.9] * 25
    clip = tmp_path / "clip"
    clip.mkdir()
    for k in range(300):  # 30 fps named by ms: under MAX_FRAMES, 1 frame number in 33 has a file
        (clip / f"c_{1_700_000 + 33 * k:012d}_keypoints.json").write_text(json.dumps({"people": [{"pose_keypoints_2d": person}]}))
    openpose.read_recording(clip)
    assert len(said) == 1 and "300 frame files numbered 1,700,000-1,709,867" in said[0] and "timestamps" in said[0]
    said.clear()
    (tmp_path / "mm.json").write_text(json.dumps([{"frame_id": 1000 + 40 * k, "instances": [_mm()]} for k in range(5)]))
    coco17.read_recording(tmp_path / "mm.json")
    assert len(said) == 1 and "5 frame files numbered 1,000-1,160" in said[0]  # a whole-clip file too
    said.clear()
    late = tmp_path / "late"  # dense numbers from a late start: no warning
    late.mkdir()
    for k in range(3):
        (late / f"v_{36000 + k:012d}_keypoints.json").write_text(json.dumps({"people": [{"pose_keypoints_2d": person}]}))
    openpose.read_recording(late)
    assert said == []


def test_a_coco_keypoint_results_list_reads_as_the_annotation_file_does(tmp_path):
    # [{image_id, category_id, keypoints, score}] (YOLO-pose val(save_json=True), MMPose's
    # CocoMetric) was refused with a hint about MMPose's keypoint_scores
    ann = json.loads((FIX / "coco annotations.json").read_text())
    results = [{"image_id": a["image_id"], "category_id": 1, "score": 0.9,
                "keypoints": [v if k % 3 != 2 else (0.9 if v > 0 else 0.0) for k, v in enumerate(a["keypoints"])]}
               for a in ann["annotations"]]
    (tmp_path / "results.json").write_text(json.dumps(results))
    frames, n_files, _ = coco17.read_recording(tmp_path / "results.json")
    ref, _, _ = coco17.read_recording(FIX / "coco annotations.json")
    # the same people; an image no entry names is an empty frame, as the annotation file's
    with_people = [i for i, f in enumerate(ref) if f]
    assert [i for i, f in enumerate(frames) if f] == [i - with_people[0] for i in with_people]
    got, ok = _track(frames[:])
    want, want_ok = _track(ref[with_people[0]:])
    np.testing.assert_array_equal(ok, want_ok[:len(ok)])
    np.testing.assert_allclose(got, want[:len(got)], atol=1e-12)


def test_a_first_frame_after_1_is_warned_of(tmp_path, monkeypatch):
    # a script that saves only frames with a detection: time 0 moved to the first saved frame
    said: list[str] = []
    monkeypatch.setattr(coco17, "warn", said.append)
    clip = tmp_path / "clip"
    clip.mkdir()
    for k in range(15, 20):
        (clip / f"frame_{k:04d}.json").write_text(json.dumps([_mm()]))
    coco17.read_recording(clip)
    assert len(said) == 1 and "first frame is number 15" in said[0] and "0-14" in said[0]
    said.clear()
    for k in (0, 1):  # counted from 0 or from 1: no warning
        start = tmp_path / f"from{k}"
        start.mkdir()
        for j in range(k, k + 3):
            (start / f"frame_{j:04d}.json").write_text(json.dumps([_mm()]))
        coco17.read_recording(start)
    assert said == []
