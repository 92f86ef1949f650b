from __future__ import annotations

import csv
import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from approach_rl import ACTIVITIES, synth
from approach_rl import runner as pipeline
from approach_rl.cli.main import app
from approach_rl.errors import InputError
from approach_rl.paths import Paths
from approach_rl.settings import Settings
from approach_rl.synth.disengagement import TABLE1_RANGES
from typer.testing import CliRunner

# The module-scoped fixture below is built once only if every test here runs on one
# xdist worker (make test uses --dist loadgroup).
pytestmark = pytest.mark.xdist_group("test_synth")

runner = CliRunner()
TINY = ["--participants", "3", "--minutes", "2"]


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    """synth -> ingest through the CLI on tiny data, once for this module."""
    root = tmp_path_factory.mktemp("project")
    raw, processed = root / "data" / "raw", root / "data" / "processed"
    res = runner.invoke(app, ["synth", "--out", str(raw), "--processed-dir", str(processed), *TINY, "--seed", "7"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["ingest", "--raw-dir", str(raw), "--processed-dir", str(processed)])
    assert res.exit_code == 0, res.output
    assert "wearable: 216 windows" in res.output
    return root


def _manifest(project: Path) -> list[dict]:
    with open(project / "data" / "raw" / "manifest.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_layout_and_manifest(project):
    rows = _manifest(project)
    assert len(rows) == 3 * 6 + 3 * 6 * 2  # one E4 session cut 6 ways, two clips per activity
    wear = [r for r in rows if r["modality"] == "wearable"]
    assert {r["activity"] for r in wear} == set(ACTIVITIES)
    assert all(float(r["end_s"]) - float(r["start_s"]) == 120.0 for r in wear)
    cams = [r for r in rows if r["modality"] == "camera"]
    assert all(r["start_s"] == r["end_s"] == "" and r["fps"] == "10" for r in cams)
    assert (project / "data" / "raw" / cams[0]["recording"]).is_dir()


def test_acc_csv_is_in_e4_format(project):
    lines = (project / "data" / "raw" / "wearable" / "P01" / "ACC.csv").read_text().splitlines()
    start = lines[0].split(", ")
    assert len(start) == 3 and len(set(start)) == 1 and start[0].endswith(".000000")
    assert lines[1] == "32.000000, 32.000000, 32.000000"
    data = np.array([[int(v) for v in line.split(",")] for line in lines[2:]])
    assert data.shape[1] == 3 and data.min() >= -128 and data.max() <= 127
    assert len(data) == 32 * (6 * 120 + 7 * 20)  # six activities, seven 20 s walks


def test_openpose_frames_have_the_real_quirks(project):
    people_counts, zero_joints, lengths = [], 0, set()
    for clip in sorted((project / "data" / "raw" / "camera").glob("*/*")):
        for f in clip.rglob("*_keypoints.json"):
            if f.is_dir():
                continue
            doc = json.loads(f.read_text())
            people_counts.append(len(doc["people"]))
            for p in doc["people"]:
                kp = p["pose_keypoints_2d"]
                lengths.add(len(kp))
                zero_joints += sum(1 for i in range(0, len(kp), 3) if kp[i : i + 3] == [0, 0, 0])
    counts = np.bincount(people_counts)
    assert lengths == {75}
    assert counts[0] > 0 and counts[2] > 0  # empty frames and two-person frames
    assert zero_joints > 0
    assert " " in clip.name  # names with spaces


def test_disengagement_spans_match_table1(project):
    with open(project / "data" / "raw" / "disengagement.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 * 6 * 2
    for activity, by_d in TABLE1_RANGES.items():
        for d, (lo, hi) in by_d.items():
            v = [int(r["disengagement"]) for r in rows if r["activity"] == activity and float(r["distance_m"]) == d]
            assert len(v) == 3 and all(0 <= x <= 100 for x in v)
            assert min(v) == pytest.approx(100 * lo, abs=1) and max(v) == pytest.approx(100 * hi, abs=1)


def test_windows_are_neither_trivial_nor_hopeless(project):
    """A nearest-class-mean rule on window mean and spread, trained on two participants and
    tested on the third, must beat chance and must not be perfect; and per-activity window
    means overlap between activities."""
    for name in ("wearable", "camera"):
        with h5py.File(project / "data" / "processed" / f"{name}.h5") as f:
            X, y, p = f["X"][:], f["y"][:], f["participant"].asstr()[:]
        width = 3 if name == "wearable" else 36
        S = X.reshape(len(X), -1, width)
        F = np.concatenate([S.mean(1), S.std(1)], 1)
        tr, te = p != "P03", p == "P03"
        mu, sd = F[tr].mean(0), F[tr].std(0) + 1e-9
        Z = (F - mu) / sd
        centres = np.stack([Z[tr & (y == k)].mean(0) for k in range(6)])
        pred = np.argmin(((Z[te, None, :] - centres[None]) ** 2).sum(-1), 1)
        acc = (pred == y[te]).mean()
        assert 0.3 < acc < 1.0, (name, acc)
        # per-activity ranges of the first mean feature overlap for some pair of activities
        ranges = [(F[y == k, 0].min(), F[y == k, 0].max()) for k in range(6)]
        assert any(a[0] < b[1] and b[0] < a[1] for i, a in enumerate(ranges) for b in ranges[i + 1 :])


def _run(cfg: synth.SynthConfig, paths: Paths) -> pipeline.StageOutcome:
    return pipeline.run_stage(synth.STAGE, Settings(synth=cfg), paths=paths)


def test_deterministic_for_a_seed(tmp_path):
    cfg = synth.SynthConfig(participants=1, minutes=0.6, seed=3, camera_clip_fraction=0.1)
    a = _run(cfg, Paths(raw=tmp_path / "a", processed=tmp_path / "pa"))
    b = _run(cfg, Paths(raw=tmp_path / "b", processed=tmp_path / "pb"))
    assert a.action == b.action == "ran" and a.result.recordings == b.result.recordings == 13
    for rel in ("manifest.csv", "disengagement.csv", "wearable/P01/ACC.csv", "camera/P01/Iron 1.5m/P01 Iron 1.5m_000000000007_keypoints.json"):
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes(), rel
    c = _run(synth.SynthConfig(participants=1, minutes=0.6, seed=4, camera_clip_fraction=0.1),
             Paths(raw=tmp_path / "c", processed=tmp_path / "pc"))
    assert c.action == "ran"
    assert (tmp_path / "a" / "wearable/P01/ACC.csv").read_bytes() != (tmp_path / "c" / "wearable/P01/ACC.csv").read_bytes()


def test_cached_and_never_overwrites_a_users_raw_folder(tmp_path, in_tmp):
    args = ["synth", "--participants", "1", "--minutes", "0.6"]
    assert runner.invoke(app, args).exit_code == 0
    again = runner.invoke(app, args)
    assert again.exit_code == 0 and "synth: up to date (nothing changed)" in again.output
    user = tmp_path / "mine"
    user.mkdir()
    (user / "manifest.csv").write_text("recording,modality,participant,activity,start_s,end_s,fps\n")
    with pytest.raises(InputError, match=r"mine/manifest.csv: expected a folder written by `approach-rl synth`"):
        _run(synth.SynthConfig(participants=1, minutes=0.6), Paths(raw=user, processed=tmp_path / "p2"))
    assert (user / "manifest.csv").read_text().count("\n") == 1


def test_bad_config_is_an_error():
    res = runner.invoke(app, ["synth", "--participants", "0"])
    assert res.exit_code == 2 and "[synth] participants = 0: expected an integer in [1, inf)" in res.output


@pytest.mark.parametrize("args, message", [
    # 0.001 min used to stop synth with an IndexError (a clip of no frames)
    (["--minutes", "0.001"], "[synth]: minutes: expected at least 0.533 (32 s, one 1024-sample wearable window)"),
    (["--minutes", "0.3"], "got 0.3"),
])
def test_sizes_without_a_window_are_refused(in_tmp, args, message):
    res = runner.invoke(app, ["synth", *args])
    assert res.exit_code == 2 and "Traceback" not in res.output and message in " ".join(res.output.split())
    assert not (in_tmp / "data").exists()
