from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
import torch
from _ar_data import tiny_config, write_both, write_windows
from approach_rl import ACTIVITIES, ar, errors
from approach_rl import runner as pipeline
from approach_rl.ar.cv import cross_validate
from approach_rl.ar.data import as_sequence, load_windows, reading
from approach_rl.ar.train import deterministic
from approach_rl.cli.main import app
from approach_rl.paths import Paths
from approach_rl.settings import Settings
from typer.testing import CliRunner

# The module-scoped fixture below is built once only if every test here runs on one
# xdist worker (make test uses --dist loadgroup).
pytestmark = pytest.mark.xdist_group("test_ar_stage")

runner = CliRunner()


def _paths(root):
    return Paths(raw=root / "raw", processed=root / "processed", models=root / "models", reports=root / "reports")


def _run(cfg, paths) -> ar.ArResult:
    return pipeline.run_stage(ar.STAGE, Settings(ar=cfg), paths=paths).result


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One tiny end-to-end run (both modalities, 3 folds, both split kinds), shared."""
    root = tmp_path_factory.mktemp("ar")
    paths = _paths(root)
    write_both(paths.processed)
    result = _run(tiny_config(), paths)
    return paths, result


def test_end_to_end_outputs_and_metrics_schema(trained):
    paths, result = trained
    metrics = json.loads((paths.reports / "ar" / "metrics.json").read_text())
    assert metrics == result.metrics
    assert set(metrics) == {"wearable", "camera"}
    for by_kind in metrics.values():
        assert set(by_kind) == {"grouped", "random"}
        for m in by_kind.values():
            assert set(m) == {"accuracy_mean", "accuracy_std", "macro_f1", "n_windows", "n_participants"}
            assert 0.0 <= m["accuracy_mean"] <= 1.0 and m["n_windows"] == 120 and m["n_participants"] == 5
    out = paths.reports / "ar"
    for name in ("report.md", "summary.csv", "folds.csv", "confusion_wearable_grouped.png",
                 "confusion_camera_random.csv", "per_class_camera_grouped.csv", "curves_wearable_random.png"):
        assert (out / name).stat().st_size > 0, name
    assert "97.40%" in (out / "report.md").read_text()
    assert paths.ar_model("wearable").exists() and paths.ar_model("camera").exists()


def test_cache_holds_one_out_of_fold_vector_per_window(trained):
    paths, _ = trained
    with h5py.File(paths.ar_predictions) as f, h5py.File(paths.wearable_h5) as src:
        assert list(f.attrs["activities"]) == list(ACTIVITIES)
        for m in ("wearable", "camera"):
            g = f[m]
            with h5py.File(paths.processed / f"{m}.h5") as inp:
                y_in, part_in = inp["y"][()], inp["participant"].asstr()[()]
            proba, fold = g["proba"][()], g["fold"][()]
            assert proba.shape == (len(y_in), 6) and proba.dtype == np.float32
            np.testing.assert_allclose(proba.sum(axis=1), 1.0, rtol=1e-5)
            np.testing.assert_array_equal(g["y"][()], y_in)
            np.testing.assert_array_equal(g["participant"].asstr()[()], part_in)
            assert set(fold) == {0, 1, 2}
            # grouped cache: each participant's windows were held out by exactly one fold
            for p in np.unique(part_in):
                assert len(np.unique(fold[part_in == p])) == 1
        assert len(src["y"]) == len(f["wearable"]["proba"])


def test_saved_model_reproduces_the_final_fit(trained):
    paths, _ = trained
    for m in ("wearable", "camera"):
        rec = ar.load_recognizer(paths.ar_model(m))
        assert rec.activities == ACTIVITIES and rec.modality == m
        assert rec.config["units"] == [8, 6]
        check = rec.info["check"]
        with h5py.File(paths.processed / f"{m}.h5") as f:
            X = f["X"][()][check["index"]]
        np.testing.assert_allclose(rec.predict_proba(X), np.asarray(check["proba"]), atol=1e-6)


def test_unchanged_stage_is_skipped_and_force_reruns(trained, capsys):
    paths, result = trained
    again = pipeline.run_stage(ar.STAGE, Settings(ar=tiny_config()), paths=paths)
    assert (again.action, again.result) == ("up to date", None)
    assert "train-ar: up to date (nothing changed)" in capsys.readouterr().out
    forced = pipeline.run_stage(ar.STAGE, Settings(ar=tiny_config()), paths=paths, force=True)
    assert forced.action == "ran" and forced.result.metrics == result.metrics


def test_same_seed_same_metrics_and_cache(tmp_path):
    """Also across fold_workers: folds trained side by side give the same numbers."""
    runs = []
    for name, workers in (("a", 1), ("b", 2)):
        cfg = tiny_config(modalities=("wearable",), final_fit=False, fold_workers=workers)
        paths = _paths(tmp_path / name)
        write_windows(paths.wearable_h5, "wearable")
        res = _run(cfg, paths)
        with h5py.File(paths.ar_predictions) as f:
            runs.append((res.metrics, f["wearable"]["proba"][()]))
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_missing_and_empty_inputs_name_the_command(tmp_path):
    paths = _paths(tmp_path)
    with pytest.raises(errors.MissingArtifactError, match="wearable.h5 not found: run `approach-rl ingest` first"):
        _run(tiny_config(), paths)
    write_windows(paths.wearable_h5, "wearable", participants=0)
    with pytest.raises(errors.MissingArtifactError, match="wearable.h5: has no windows: run `approach-rl ingest`"):
        _run(tiny_config(modalities=("wearable",)), paths)


def test_too_few_participants_for_the_folds(tmp_path):
    paths = _paths(tmp_path)
    write_windows(paths.wearable_h5, "wearable", participants=2)
    with pytest.raises(errors.InputError, match="expected at least 3 participants for 3 grouped folds, got 2"):
        _run(tiny_config(modalities=("wearable",)), paths)


def test_cli_runs_and_reports_errors(in_tmp):
    result = runner.invoke(app, ["train-ar", "--device", "cpu"])
    assert result.exit_code == 3
    assert "run `approach-rl ingest` first" in result.output
    write_both(in_tmp / "data" / "processed", participants=3, per_class=2)
    (in_tmp / "approach-rl.toml").write_text(
        "[ar]\nunits = [4, 4]\nwearable_steps = 8\ncamera_steps = 5\nepochs_max = 1\ncpu_threads = 1\n"
        "final_fit = false\nsplit_kinds = [\"grouped\"]\n"
    )
    result = runner.invoke(app, ["train-ar", "--folds", "3", "--device", "cpu", "--seed", "3"])
    assert result.exit_code == 0, result.output
    assert "wearable grouped folds: accuracy" in result.output
    result = runner.invoke(app, ["train-ar", "--folds", "3", "--wearable-steps", "7"])
    assert result.exit_code == 2 and "wearable_steps: expected a divisor of 1024" in result.output


def test_grid_search_rows_are_the_same_on_every_executor(tmp_path):
    """Each (pair, fold) fit is a task; inline and two local worker processes give the same
    rows, and a pair's row is what cross-validating that pair alone gives."""
    paths = _paths(tmp_path)
    write_windows(paths.wearable_h5, "wearable")
    base = dict(modalities=("wearable",), split_kinds=("grouped",), final_fit=False, grid=True,
                grid_units=(4, 6, 2), epochs_max=1)
    tables = {}
    for ex in ("inline", "local"):
        pipeline.run_stage(ar.STAGE, Settings(ar=tiny_config(**base, grid_executor=ex, grid_workers=2)),
                           paths=paths, force=True)
        tables[ex] = (paths.reports / "ar" / "grid_wearable.csv").read_text()
    assert tables["inline"] == tables["local"]
    lines = tables["inline"].splitlines()
    assert lines[0] == "units1,units2,accuracy_mean,accuracy_std,macro_f1"
    assert sorted(tuple(map(int, row.split(",")[:2])) for row in lines[1:]) == [(4, 4), (4, 6), (6, 4), (6, 6)]
    cfg = tiny_config(**base)
    w = load_windows(paths.wearable_h5, "wearable")
    seqs = as_sequence(w.X, *reading("wearable", cfg.wearable_steps))
    with deterministic(torch.device("cpu"), 1):
        alone = cross_validate(w, seqs, cfg, "grouped", device=torch.device("cpu"), units=(6, 4))
    row = next(r for r in lines[1:] if r.startswith("6,4,"))
    assert row.split(",")[2] == f"{alone.metrics['accuracy_mean']:.4f}"
