from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from approach_rl import ACTIVITIES, ingest
from approach_rl import runner as pipeline
from approach_rl.cli.main import app
from approach_rl.errors import InputError
from approach_rl.ingest.config import IngestConfig
from approach_rl.paths import Paths
from approach_rl.settings import Settings
from typer.testing import CliRunner

FIX = Path(__file__).parent / "fixtures" / "openpose"
runner = CliRunner()


@pytest.fixture
def raw(tmp_path) -> Path:
    """One E4 session cut into two segments, three camera clips (one with a long dropout)."""
    root = tmp_path / "data" / "raw"
    (root / "e4 P1").mkdir(parents=True)
    t = np.arange(3000) / 32
    rows = np.stack([np.round(30 * np.sin(t)), np.round(10 * np.cos(3 * t)), np.full_like(t, 64)], 1).astype(int)
    head = "1600000000.000000, 1600000000.000000, 1600000000.000000\n32.000000, 32.000000, 32.000000\n"
    (root / "e4 P1" / "ACC.csv").write_text(head + "".join(f"{a},{b},{c}\n" for a, b, c in rows))
    shutil.copytree(FIX / "body25 pixels", root / "cam P1")
    shutil.copytree(FIX / "body25 unit", root / "cam P2")
    shutil.copytree(FIX / "body25 pixels", root / "cam P3")
    for f in sorted((root / "cam P3").iterdir())[:30]:
        f.write_text(json.dumps({"version": 1.3, "people": []}))
    (root / "manifest.csv").write_text(
        "recording,modality,participant,activity,start_s,end_s,fps\n"
        "e4 P1,wearable,P1,PC,0,40,\n"
        "e4 P1,wearable,P1,phone,45,93.75,\n"
        "cam P1,camera,P1,TV,,,10\n"
        "cam P2,camera,P2,TV,,,10\n"
        "cam P3,camera,P3,Couch,,,10\n"
    )
    return root


def _paths(raw: Path) -> Paths:
    return Paths(raw=raw, processed=raw.parent / "processed")


def _run(paths: Paths) -> ingest.IngestResult:
    return pipeline.run_stage(ingest.STAGE, Settings(), paths=paths).result


def test_windows_shapes_and_attributes(raw):
    res = _run(_paths(raw))
    assert res.windows == {"wearable": 5, "camera": 5}
    assert res.dropped["camera"] == {"too many frames without a person (windows)": 1}
    with h5py.File(res.wearable) as f:
        assert f["X"].shape == (5, 3072) and f["X"].dtype == np.float32
        assert f["y"].dtype == np.int64 and list(f["y"][:]) == [0, 0, 1, 1, 1]
        assert list(f["participant"].asstr()[:]) == ["P1"] * 5
        assert list(f["recording"].asstr()[:]) == ["e4 P1"] * 5
        np.testing.assert_allclose(f["start_s"][:], [0, 8, 45, 53, 61])
        assert list(f.attrs["activities"]) == list(ACTIVITIES)
        assert json.loads(f.attrs["config"])["wearable_stride_samples"] == 256
        assert set(json.loads(f.attrs["source_hashes"])) == {"e4 P1"}
        x = f["X"][2].reshape(1024, 3)
        np.testing.assert_allclose(x[:, 2], 1.0)  # 64 counts = 1 g, sample-major x, y, z
        np.testing.assert_allclose(x[0, 0], np.round(30 * np.sin(45.0)) / 64)
    with h5py.File(res.camera) as f:
        assert f["X"].shape == (5, 3600) and f["X"].dtype == np.float32
        assert list(f["participant"].asstr()[:]) == ["P1", "P1", "P2", "P2", "P3"]
        np.testing.assert_allclose(f["start_s"][:], [0, 2, 0, 2, 2])
        X = f["X"][:]
        np.testing.assert_allclose(X[0], X[2], atol=1e-3)  # pixel and 0-1 coordinates agree
        frame = X[0].reshape(100, 18, 2)[0]
        np.testing.assert_allclose(frame[1], 0.0, atol=1e-6)  # neck-centred


def test_a_camera_segment_that_starts_later_is_cut_from_its_own_frames(raw):
    # the same clip twice: whole (windows every 5 frames), and from 1.5 s on
    shutil.copytree(raw / "cam P1", raw / "cam P4")
    m = raw / "manifest.csv"
    m.write_text(m.read_text() + "cam P4,camera,P4,TV,1.5,,10\n")
    cfg = Settings(ingest=IngestConfig(camera_stride_frames=5))
    res = pipeline.run_stage(ingest.STAGE, cfg, paths=_paths(raw)).result
    with h5py.File(res.camera) as f:
        part, start, X = f["participant"].asstr()[:], f["start_s"][:], f["X"][:]
    late = part == "P4"
    np.testing.assert_allclose(start[late], [1.5, 2.0])  # frames 15 on: windows at 15 and 20
    for t, x in zip(start[late], X[late], strict=True):
        whole = (part == "P1") & np.isclose(start, t)
        assert whole.sum() == 1
        np.testing.assert_allclose(x, X[whole][0], atol=1e-6)


def test_a_window_with_too_many_missing_joints_is_dropped(raw):
    """docs/data.md, step 6: a person seen with only the nose, neck, shoulders and hips (12 of
    the 18 COCO joints missing) in every frame is a person, but not a window."""
    shutil.copytree(raw / "cam P1", raw / "cam P5")
    for f in (raw / "cam P5").iterdir():
        doc = json.loads(f.read_text())
        for person in doc["people"]:
            k = person["pose_keypoints_2d"]
            for j in (3, 4, 6, 7, 10, 11, 13, 14, 15, 16, 17, 18):  # BODY_25 arms, legs, face
                k[3 * j : 3 * j + 3] = [0.0, 0.0, 0.0]
        f.write_text(json.dumps(doc))
    m = raw / "manifest.csv"
    m.write_text(m.read_text() + "cam P5,camera,P5,TV,,,10\n")
    res = _run(_paths(raw))
    assert res.windows["camera"] == 5  # as without P5
    assert res.dropped["camera"]["too many missing joints (windows)"] == 2
    with h5py.File(res.camera) as f:
        assert "P5" not in set(f["participant"].asstr()[:])


def test_cached_rerun_and_force(raw, in_tmp):
    shutil.move(str(raw.parent), in_tmp / "data")
    first = runner.invoke(app, ["ingest"])
    assert first.exit_code == 0, first.output
    assert "wearable: 5 windows" in first.output and "too many frames without a person" in first.output
    again = runner.invoke(app, ["ingest"])
    assert again.exit_code == 0 and "ingest: up to date (nothing changed)" in again.output
    # a setting of the stage's own is part of its cache key: no --force needed
    stride = runner.invoke(app, ["ingest", "--camera-stride", "10"])
    assert stride.exit_code == 0 and "camera: 8 windows" in stride.output, stride.output
    forced = runner.invoke(app, ["ingest", "--force", "--camera-stride", "10"])
    assert forced.exit_code == 0 and "camera: 8 windows" in forced.output
    # a permission that changes no window keeps the windows up to date
    allowed = runner.invoke(app, ["ingest", "--camera-stride", "10", "--allow-outside-raw"])
    assert "ingest: up to date (nothing changed)" in allowed.output, allowed.output


def test_bad_input_stops_without_partial_artifacts(raw):
    (raw / "e4 P1" / "ACC.csv").write_text("-34,-23,45\n-38,-21,47\n")
    with pytest.raises(InputError, match=r"ACC.csv:1: expected the E4 header row"):
        _run(_paths(raw))
    processed = raw.parent / "processed"
    assert not processed.exists() or not any(processed.glob("*.h5*"))


def test_end_past_the_recording(raw):
    m = raw / "manifest.csv"
    m.write_text(m.read_text().replace("45,93.75", "45,200"))
    with pytest.raises(InputError, match=r"manifest.csv:3: expected end_s within recording 'e4 P1' \(93.8 s long\), got 200"):
        _run(_paths(raw))


def test_cli_error_is_one_line(raw):
    m = raw / "manifest.csv"
    m.write_text(m.read_text().replace("Couch", "Sleep"))
    res = runner.invoke(app, ["ingest", "--raw-dir", str(raw), "--processed-dir", str(raw.parent / "p")])
    assert res.exit_code == 2
    assert "manifest.csv:6: expected an activity in" in res.output and "Traceback" not in res.output


def test_truncated_frame_skip_option(raw):
    f = sorted((raw / "cam P1").iterdir())[50]
    f.write_text(f.read_text()[:40])
    res = runner.invoke(app, ["ingest", "--raw-dir", str(raw), "--processed-dir", str(raw.parent / "p")])
    assert res.exit_code == 2 and "expected OpenPose JSON, got invalid or truncated JSON" in res.output
    res = runner.invoke(app, ["ingest", "--raw-dir", str(raw), "--processed-dir", str(raw.parent / "p"), "--bad-frame", "skip"])
    assert res.exit_code == 0 and "unreadable JSON frames skipped" in res.output


def test_segments_too_short_for_a_window_are_named_by_their_lines(raw, monkeypatch):
    import approach_rl.ingest.stage as stage

    said: list[str] = []
    monkeypatch.setattr(stage, "warn", said.append)
    man = raw / "manifest.csv"
    man.write_text(man.read_text() + "e4 P1,wearable,P1,TV,80,,\n")  # 13.75 s to the end
    man.write_text(man.read_text().replace("e4 P1,wearable,P1,phone,45,93.75,", "e4 P1,wearable,P1,phone,45,60,"))
    res = _run(_paths(raw))
    assert res.dropped["wearable"] == {"segment shorter than one window (segments)": 2}
    assert [m for m in said if "shorter" in m] == [
        f"ingest: 2 wearable segment(s) shorter than one window (32 s) gave no windows: {man} lines 3, 7"]


def test_segments_whose_windows_were_all_dropped_and_missing_activities_are_named(raw, monkeypatch):
    # a clip with no person in any frame, and Couch then absent from the camera windows, used
    # to pass ingest and train-ar silently until train-policy refused the prediction cache
    import approach_rl.ingest.stage as stage

    said: list[str] = []
    monkeypatch.setattr(stage, "warn", said.append)
    for f in (raw / "cam P3").iterdir():
        f.write_text(json.dumps({"version": 1.3, "people": []}))
    _run(_paths(raw))
    man = raw / "manifest.csv"
    assert (f"ingest: 1 camera segment(s) gave no windows, every window dropped (too many frames "
            f"without a person (windows); see the table above): {man} lines 6") in said, said
    lacking = [m for m in said if m.startswith("ingest: no camera windows of ")]
    assert lacking and lacking[0].startswith("ingest: no camera windows of PC, Phone, Coffee, Iron, Couch: ")
    assert "add camera recordings of PC, Phone, Coffee, Iron, Couch, or leave camera out with [ar] modalities" in lacking[0]


def test_a_lost_clip_whose_person_and_activity_keep_windows_is_information(raw, monkeypatch):
    # the demo loses one of a person's two Iron clips: said, not warned of
    import approach_rl.ingest.stage as stage

    warned, told = [], []
    monkeypatch.setattr(stage, "warn", warned.append)
    monkeypatch.setattr(stage, "info", told.append)
    shutil.copytree(raw / "cam P3", raw / "cam P3b")
    for f in (raw / "cam P3b").iterdir():
        f.write_text(json.dumps({"version": 1.3, "people": []}))
    man = raw / "manifest.csv"
    man.write_text(man.read_text() + "cam P3b,camera,P3,Couch,,,10\n")
    _run(_paths(raw))
    assert not [m for m in warned if "gave no windows" in m]
    assert [m for m in told if "1 camera segment(s) gave no windows" in m and f"{man} lines 7" in m]
