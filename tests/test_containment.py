"""Inputs from someone else stay inside the project: manifest recordings resolve inside the raw
folder, HDF5 inputs hold their own data, and a file that is not ours is one line, not a
traceback."""

from __future__ import annotations

import os

import h5py
import numpy as np
import pytest
from approach_rl import runner as pipeline
from approach_rl import settings
from approach_rl.cli.main import app
from approach_rl.errors import InputError
from approach_rl.paths import Paths
from approach_rl.sim.predictions import PredictionPools
from typer.testing import CliRunner

runner = CliRunner()
HEAD = "recording,modality,participant,activity,start_s,end_s,fps\n"


def _e4(folder):
    """An E4 export folder: 3000 samples at 32 Hz, enough for a few 1024-sample windows."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(3000) / 32
    rows = np.stack([np.round(30 * np.sin(t)), np.round(10 * np.cos(3 * t)), np.full_like(t, 64)], 1)
    head = "1600000000.000000, 1600000000.000000, 1600000000.000000\n32.000000, 32.000000, 32.000000\n"
    (folder / "ACC.csv").write_text(head + "".join(f"{a:.0f},{b:.0f},{c:.0f}\n" for a, b, c in rows))
    return folder


@pytest.fixture
def project(in_tmp):
    """data/raw with a manifest, and an E4 session outside data/raw (in a sibling folder)."""
    raw = in_tmp / "data" / "raw"
    raw.mkdir(parents=True)
    _e4(in_tmp / "elsewhere" / "e4")
    return raw


def _one_line(result, *parts: str) -> None:
    assert result.exit_code != 0, result.output
    assert len(result.output.strip().splitlines()) == 1, result.output
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    for part in parts:
        assert part in result.output, result.output


def _manifest(raw, recording: str) -> None:
    (raw / "manifest.csv").write_text(HEAD + f"{recording},wearable,P1,PC,0,90,\n")


def _outside_by_symlink_folder(raw, in_tmp):
    os.symlink(in_tmp / "elsewhere" / "e4", raw / "e4 P1")
    return "e4 P1"


def _outside_by_symlink_file(raw, in_tmp):
    (raw / "e4 P1").mkdir()
    os.symlink(in_tmp / "elsewhere" / "e4" / "ACC.csv", raw / "e4 P1" / "ACC.csv")
    return "e4 P1"


@pytest.mark.parametrize("recording", [
    lambda raw, tmp: "../../elsewhere/e4",
    lambda raw, tmp: str(tmp / "elsewhere" / "e4"),
    _outside_by_symlink_folder,
    _outside_by_symlink_file,
], ids=["dot-dot", "absolute", "symlinked folder", "symlinked ACC.csv"])
def test_a_recording_outside_the_raw_folder_is_refused(project, in_tmp, recording):
    _manifest(project, recording(project, in_tmp))
    _one_line(runner.invoke(app, ["ingest"]), "manifest.csv:2: expected a recording inside the raw folder",
              "--allow-outside-raw")
    assert not (in_tmp / "data" / "processed" / "wearable.h5").exists()
    # status reports it too, before anything runs
    ingest_row = next(r for r in pipeline.status(settings.load()) if r.stage.name == "ingest")
    assert ingest_row.reason.startswith("would fail: ") and "inside the raw folder" in ingest_row.reason


@pytest.mark.parametrize("sub", ["", "sub", "a/b"], ids=["top", "one down", "two down"])
def test_a_symlinked_frame_file_in_a_camera_folder_is_refused(project, in_tmp, sub):
    (project / "cam" / sub).mkdir(parents=True)
    secret = in_tmp / "elsewhere" / "secret.json"
    secret.write_text('{"people": []}')
    os.symlink(secret, project / "cam" / sub / "x_000000000000_keypoints.json")
    (project / "manifest.csv").write_text(HEAD + "cam,camera,P1,TV,,,10\n")
    _one_line(runner.invoke(app, ["ingest"]), "x_000000000000_keypoints.json", "inside the raw folder")


@pytest.mark.parametrize("how", [["ingest", "--allow-outside-raw"], ["ingest", "--config", "allow.toml"]])
def test_allow_outside_raw_permits_it(project, in_tmp, how):
    (in_tmp / "allow.toml").write_text("[ingest]\nallow_outside_raw = true\n")
    _manifest(project, "../../elsewhere/e4")
    result = runner.invoke(app, how)
    assert result.exit_code == 0, result.output
    with h5py.File(in_tmp / "data" / "processed" / "wearable.h5") as f:
        assert len(f["X"]) > 0


def test_a_symlinked_folder_inside_a_camera_folder_is_checked_too(project, in_tmp):
    (project / "cam").mkdir()
    (in_tmp / "elsewhere" / "frames").mkdir(parents=True)
    os.symlink(in_tmp / "elsewhere" / "frames", project / "cam" / "frames")
    (project / "manifest.csv").write_text(HEAD + "cam,camera,P1,TV,,,10\n")
    _one_line(runner.invoke(app, ["ingest"]), "frames", "inside the raw folder")


def test_a_symlink_that_stays_inside_is_fine(project):
    _e4(project / "sessions" / "P1")
    os.symlink(project / "sessions" / "P1", project / "e4 P1")
    _manifest(project, "e4 P1")
    assert runner.invoke(app, ["ingest"]).exit_code == 0


# -- HDF5 inputs ------------------------------------------------------------------------------


def _predictions(path, n=60, **tweak):
    """A valid ar_predictions.h5; ``tweak(f)`` then changes it."""
    g = np.random.default_rng(0)
    with h5py.File(path, "w") as f:
        for m in ("wearable", "camera"):
            f.create_dataset(f"{m}/proba", data=g.dirichlet(np.ones(6), size=n).astype(np.float32))
            f.create_dataset(f"{m}/y", data=np.arange(n) % 6)
    return path


def _external_link(path, outside):
    _predictions(outside)
    with h5py.File(path, "a") as f:
        del f["camera/proba"]
        f["camera/proba"] = h5py.ExternalLink(str(outside), "/camera/proba")


def _soft_link(path, outside):
    with h5py.File(path, "a") as f:
        f["camera/alias"] = h5py.SoftLink("/wearable/proba")


def _external_storage(path, outside):
    outside.write_bytes(np.zeros((60, 6), np.float32).tobytes())
    with h5py.File(path, "a") as f:
        del f["camera/proba"]
        f.create_dataset("camera/proba", shape=(60, 6), dtype=np.float32, external=[(str(outside), 0, 60 * 24)])


def _virtual(path, outside):
    _predictions(outside)
    layout = h5py.VirtualLayout(shape=(60, 6), dtype=np.float32)
    layout[:] = h5py.VirtualSource(str(outside), "camera/proba", shape=(60, 6))
    with h5py.File(path, "a") as f:
        del f["camera/proba"]
        f.create_virtual_dataset("camera/proba", layout)


@pytest.mark.parametrize(("tweak", "message"), [
    (_external_link, "/camera/proba is a link to"),
    (_soft_link, "/camera/alias is a SoftLink: expected only datasets and groups"),
    (_external_storage, "/camera/proba keeps its data in other files"),
    (_virtual, "/camera/proba keeps its data in other files"),
], ids=["external link", "soft link", "external storage", "virtual dataset"])
def test_hdf5_inputs_that_read_other_files_are_refused(tmp_path, tweak, message):
    path = _predictions(tmp_path / "ar_predictions.h5")
    tweak(path, tmp_path / "outside.h5")
    with pytest.raises(InputError, match=f"^{path}: ") as exc:
        PredictionPools.load(path)
    assert message in str(exc.value)


def test_a_hard_link_cycle_is_read_once(tmp_path):
    path = _predictions(tmp_path / "ar_predictions.h5")
    with h5py.File(path, "a") as f:
        f["camera/loop"] = f["camera"]
    assert PredictionPools.load(path).count.sum() == 120


def test_a_garbage_prediction_cache_is_one_line(paper_project):
    paper_project.ar_predictions.write_bytes(b"not hdf5 at all\n" * 10)
    _one_line(runner.invoke(app, ["train-policy", "p1", "--episodes", "256"]),
              f"{paper_project.ar_predictions}: not an HDF5 file written by approach-rl train-ar")


def test_an_external_link_in_the_prediction_cache_stops_evaluate_reading_outside(paper_project, in_tmp):
    path = _predictions(paper_project.ar_predictions)
    _external_link(path, in_tmp / "outside.h5")
    _one_line(runner.invoke(app, ["train-policy", "p1", "--episodes", "256"]), "is a link to")


@pytest.mark.parametrize("modality", ["wearable", "camera"])
def test_a_garbage_windows_file_is_one_line(in_tmp, modality):
    paths = Paths()
    paths.processed.mkdir(parents=True)
    for m in ("wearable", "camera"):
        (paths.processed / f"{m}.h5").write_bytes(b"\x89HDF garbage" if m == modality else b"")
    _one_line(runner.invoke(app, ["train-ar"]), "not an HDF5 file written by approach-rl ingest")


@pytest.mark.parametrize("name, command", [("manifest.csv", "ingest"), ("disengagement.csv", "derive-ranges")])
def test_a_symlinked_manifest_or_score_file_is_refused(project, in_tmp, name, command):
    secret = in_tmp / "elsewhere" / "secret.txt"
    secret.write_text("SECRET_TOKEN=hunter2\n")
    (project / name).unlink(missing_ok=True)
    os.symlink(secret, project / name)
    res = runner.invoke(app, [command])
    _one_line(res, f"{name}: expected the", "inside the raw folder", "--allow-outside-raw")
    assert "hunter2" not in res.output


def test_a_loop_of_links_in_a_camera_folder_is_one_line(project):
    (project / "cam" / "sub").mkdir(parents=True)
    os.symlink("loop", project / "cam" / "sub" / "loop")
    (project / "manifest.csv").write_text(HEAD + "cam,camera,P1,TV,,,10\n")
    _one_line(runner.invoke(app, ["ingest"]), "loop")
