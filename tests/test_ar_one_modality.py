"""Datasets with one modality only (issue 13, item 1): train-ar trains what has windows, the
cache holds it, the simulation fills the other band from the stand-in and the report says so."""

from __future__ import annotations

import csv
import shutil

import h5py
import numpy as np
import pytest
from _ar_data import tiny_config, write_windows
from approach_rl import ACTIVITIES, ar, errors, ingest, runner, settings, synth
from approach_rl.ar.data import input_floats
from approach_rl.cli.main import app
from approach_rl.paths import Paths
from approach_rl.policy.world import load_world
from approach_rl.settings import Settings
from approach_rl.sim.predictions import STAND_IN, PredictionPools
from approach_rl.sim.user_model import UserModel
from conftest import SHARED_FIXTURES
from typer.testing import CliRunner

cli = CliRunner()
OTHER = {"wearable": "camera", "camera": "wearable"}


def _paths(root) -> Paths:
    return Paths(raw=root / "raw", processed=root / "processed", models=root / "models", reports=root / "reports")


def _empty(path, modality):
    """What ingest writes for a modality the manifest has no usable segment of."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        f.create_dataset("X", data=np.zeros((0, input_floats(modality)), np.float32))
        f.create_dataset("y", data=np.zeros(0, np.int64))
        f.create_dataset("participant", data=np.array([], dtype=object), dtype=h5py.string_dtype("utf-8"))
        f.attrs["activities"] = list(ACTIVITIES)


@pytest.mark.parametrize("present", ["wearable", "camera"])
def test_train_ar_trains_the_modality_with_windows(tmp_path, capsys, present):
    paths = _paths(tmp_path)
    missing = OTHER[present]
    write_windows(paths.processed / f"{present}.h5", present, participants=3, per_class=2)
    _empty(paths.processed / f"{missing}.h5", missing)
    # an earlier run's files of the modality now missing: removed, not left beside the new ones
    stale = [paths.ar_model(missing), paths.reports / "ar" / f"confusion_{missing}_grouped.csv",
             paths.reports / "ar" / f"curves_{missing}_random.png"]
    for f in stale:
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text("an earlier run's")
    cfg = Settings(ar=tiny_config(split_kinds=("grouped",), cache_split="grouped"))
    out = runner.run_stage(ar.STAGE, cfg, paths=paths)
    assert out.action == "ran" and set(out.result.metrics) == {present}
    said = "".join(capsys.readouterr().out.split())  # the console wraps long lines, even paths
    assert said.count("skipped") == 1
    line = f"training {present} only; skipped {missing} ({paths.processed / f'{missing}.h5'} has no windows)"
    assert "".join(line.split()) in said
    with h5py.File(paths.ar_predictions) as f:
        assert list(f) == [present]
    assert paths.ar_model(present).exists() and not any(f.exists() for f in stale)
    assert (paths.reports / "ar" / f"confusion_{present}_grouped.csv").exists()
    assert f"{missing}: not trained" in (paths.reports / "ar" / "report.md").read_text()
    # the stage's outputs are what it wrote: a second run is up to date
    assert runner.run_stage(ar.STAGE, cfg, paths=paths).action == "up to date"

    pools = PredictionPools.load(paths.ar_predictions)
    assert pools.source == {present: str(paths.ar_predictions), missing: STAND_IN}
    assert pools.stand_in_modalities == (missing,)
    # the missing band is exactly the stand-in's pool, the trained one the cache's rows
    full = PredictionPools.stand_in()
    k = 0 if missing == "camera" else 1
    rows = slice(pools.start[k, 0], pools.start[k, 0] + pools.count[k].sum())
    rows_full = slice(full.start[k, 0], full.start[k, 0] + full.count[k].sum())
    np.testing.assert_array_equal(pools.proba[rows], full.proba[rows_full])
    assert pools.count[1 - k].sum() == 3 * 6 * 2
    band = pools.bands(2.5)
    assert f"the stand-in {missing} recognizer" in band and f"the trained {present} recognizer" in band

    UserModel.paper().save(paths.user_model)
    capsys.readouterr()
    load_world(paths)
    err = capsys.readouterr().err
    assert f"has no {missing} predictions" in err and "stand-in" in err
    load_world(paths, quiet=True)
    assert "warning" not in capsys.readouterr().err


def test_no_windows_anywhere_is_one_line_naming_the_files(tmp_path):
    paths = _paths(tmp_path)
    for m in ("wearable", "camera"):
        _empty(paths.processed / f"{m}.h5", m)
    with pytest.raises(errors.MissingArtifactError) as exc:
        runner.run_stage(ar.STAGE, Settings(ar=tiny_config()), paths=paths)
    msg = str(exc.value)
    assert "\n" not in msg and "wearable.h5 and" in msg and "camera.h5: have no windows" in msg
    assert "run `approach-rl ingest`" in msg
    # one configured modality, empty: the error names it even though the other has windows
    write_windows(paths.processed / "wearable.h5", "wearable", participants=3, per_class=2)
    with pytest.raises(errors.MissingArtifactError, match=r"camera.h5: has no windows: run `approach-rl ingest` on recordings with camera data first$"):
        runner.run_stage(ar.STAGE, Settings(ar=tiny_config(modalities=("camera",))), paths=paths)


def test_a_missing_windows_file_is_skipped_and_status_is_stable(tmp_path):
    paths = _paths(tmp_path)
    write_windows(paths.processed / "camera.h5", "camera", participants=3, per_class=2)
    cfg = Settings(ar=tiny_config(split_kinds=("grouped",), final_fit=False))
    assert runner.run_stage(ar.STAGE, cfg, paths=paths).action == "ran"
    assert runner.run_stage(ar.STAGE, cfg, paths=paths).action == "up to date"
    # windows for the other modality later: train-ar is stale again
    write_windows(paths.processed / "wearable.h5", "wearable", participants=3, per_class=2)
    assert runner.run_stage(ar.STAGE, cfg, paths=paths).result.metrics.keys() == {"camera", "wearable"}


def _drop_modality(raw, modality):
    manifest = raw / "manifest.csv"
    rows = list(csv.reader(manifest.open()))
    kept = [rows[0]] + [r for r in rows[1:] if r[1] != modality]
    with manifest.open("w", newline="") as f:
        csv.writer(f).writerows(kept)


@pytest.mark.slow
def test_wearable_only_demo_runs_end_to_end(in_tmp):
    """synth, drop the camera rows, then every stage: the report names each band's recognizer."""
    cfg = settings.load(quick=True)
    runner.run_stage(synth.STAGE, cfg)
    _drop_modality(in_tmp / "data" / "raw", "camera")
    res = runner.run(cfg)
    assert "evaluate" in res.ran
    md = (in_tmp / "reports" / "report.md").read_text()
    assert ("Recognizer per distance band: d <= 2.5 m: the stand-in camera recognizer (no trained "
            "camera predictions); d > 2.5 m: the trained wearable recognizer") in md


def test_camera_only_demo_ingests_and_trains(in_tmp):
    (in_tmp / "approach-rl.toml").write_text(
        "[synth]\ncamera_clip_fraction = 0.15\n"
        '[ar]\nfolds = 3\nepochs_max = 2\npatience_epochs = 1\nsplit_kinds = ["grouped"]\n'
        "units = [8, 6]\nbatch_size = 128\ncamera_steps = 10\n")
    # short camera clips (as run --quick has): every clip yields windows
    res = cli.invoke(app, ["synth", "--participants", "3", "--minutes", "2"])
    assert res.exit_code == 0, res.output
    _drop_modality(in_tmp / "data" / "raw", "wearable")
    assert cli.invoke(app, ["ingest"]).exit_code == 0
    res = cli.invoke(app, ["train-ar"])
    assert res.exit_code == 0, res.output
    assert "trainingcameraonly;skippedwearable" in "".join(res.output.split())
    assert PredictionPools.load(Paths().ar_predictions).stand_in_modalities == ("wearable",)


def test_real_e4_exports_wearable_only(tmp_path):
    """Two real E4 sessions (../shared/fixtures/e4) as two participants, no camera at all."""
    e4 = SHARED_FIXTURES / "e4"
    if not e4.is_dir():
        pytest.skip(f"real E4 fixtures not found at {e4}")
    paths = _paths(tmp_path)
    rows = [["recording", "modality", "participant", "activity", "start_s", "end_s", "fps"]]
    for name, who, span in (("flirt-2019", "F", 50.0), ("msr2023", "M", 100.0)):
        (paths.raw / name).mkdir(parents=True)
        shutil.copy(e4 / name / "ACC.csv", paths.raw / name / "ACC.csv")
        rows += [[name, "wearable", who, a, f"{i * span:.1f}", f"{(i + 1) * span:.1f}", ""]
                 for i, a in enumerate(ACTIVITIES)]
    with paths.manifest.open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    cfg = Settings(ar=tiny_config(folds=2, split_kinds=("grouped",)))
    windows = runner.run_stage(ingest.STAGE, cfg, paths=paths).result.windows
    assert windows["camera"] == 0 and windows["wearable"] > 12
    metrics = runner.run_stage(ar.STAGE, cfg, paths=paths).result.metrics
    assert metrics["wearable"]["grouped"]["n_participants"] == 2 and "camera" not in metrics
