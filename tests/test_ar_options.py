"""[ar] model = "cnn", the augmentation and the learning-rate schedule (issue 13, item 3): the
same prediction cache and model-file contract as the LSTM, and one seed gives one result."""

from __future__ import annotations

import csv

import h5py
import numpy as np
import pytest
import torch
from _ar_data import tiny_config, write_windows
from approach_rl import ACTIVITIES, ar, config, errors, runner
from approach_rl.ar.cnn import CnnNet
from approach_rl.ar.model import Recognizer, load_recognizer
from approach_rl.ar.train import augment, fit
from approach_rl.paths import Paths
from approach_rl.settings import Settings


def _paths(root) -> Paths:
    return Paths(raw=root / "raw", processed=root / "processed", models=root / "models", reports=root / "reports")


def test_cnn_reads_every_sample_and_round_trips(tmp_path):
    cfg = tiny_config(model="cnn", cnn_channels=8)
    assert cfg.steps("wearable") == 1024 and cfg.steps("camera") == 100
    net = CnnNet(3, 8, len(ACTIVITIES))
    net.init_weights(torch.Generator().manual_seed(0))
    assert net(torch.zeros(4, 1024, 3)).shape == (4, 6)
    rec = Recognizer(net, modality="wearable", activities=ACTIVITIES, config={}, steps=1024, features=3)
    X = np.random.default_rng(0).standard_normal((5, 3072)).astype(np.float32)
    back = load_recognizer(rec.save(tmp_path / "ar_wearable.pt"))  # torch.load(weights_only=True)
    assert back.model == "cnn" and isinstance(back.net, CnnNet)
    np.testing.assert_array_equal(back.predict_proba(X), rec.predict_proba(X))


def test_a_model_file_of_unknown_kind_is_refused(tmp_path):
    path = tmp_path / "ar_wearable.pt"
    Recognizer(CnnNet(3, 4, 6), modality="wearable", activities=ACTIVITIES, config={}, steps=1024, features=3).save(path)
    blob = torch.load(path, weights_only=True)
    torch.save({**blob, "model": "transformer"}, path)
    with pytest.raises(errors.InputError, match="expected a recognizer of kind lstm or cnn or gb, got 'transformer'"):
        load_recognizer(path)


def _only(**augment) -> object:
    """tiny_config with every augmentation off except ``augment``."""
    off = dict(augment_rotation_deg=0.0, augment_scale=0.0, augment_shift_samples=0, augment_jitter_g=0.0)
    return tiny_config(**{**off, **augment})


def test_augment_rotates_scales_and_jitters_per_window():
    xb = torch.randn(6, 16, 192)  # 16 steps of 64 x, y, z samples
    rot = _only(augment_rotation_deg=40)
    out = augment(xb, rot, torch.Generator().manual_seed(0))
    norms = lambda t: t.reshape(6, -1, 3).norm(dim=2)  # noqa: E731
    torch.testing.assert_close(norms(out), norms(xb))  # a rotation keeps every sample's length
    assert not torch.allclose(out, xb)
    again = augment(xb, rot, torch.Generator().manual_seed(0))
    torch.testing.assert_close(out, again, rtol=0, atol=0)
    scaled = augment(xb, _only(augment_scale=0.5), torch.Generator().manual_seed(1))
    ratio = (scaled / xb).reshape(6, -1)
    torch.testing.assert_close(ratio, ratio[:, :1].expand_as(ratio))  # one factor per window
    assert ((ratio[:, 0] > 0.5) & (ratio[:, 0] < 1.5)).all()
    rolled = augment(xb, _only(augment_shift_samples=20), torch.Generator().manual_seed(2))
    for w in range(6):  # each window is a circular shift of itself by 0..20 samples
        a, b = xb[w].reshape(-1, 3), rolled[w].reshape(-1, 3)
        assert any(torch.equal(torch.roll(a, -k, dims=0), b) for k in range(21))


@pytest.mark.parametrize("changes", [
    {"model": "cnn", "cnn_channels": 8},
    {"lr_schedule": "cosine", "augment_rotation_deg": 20, "augment_scale": 0.2, "augment_jitter_g": 0.05,
     "augment_shift_samples": 16},
    {"wearable_reading": "summary", "lstm_output": "mean"},
    {"wearable_reading": "summary", "lstm_output": "mean", "weight_average": 0.9},
    {"model": "gb"},
])
def test_fit_is_deterministic_with_each_option(changes):
    rng = np.random.default_rng(0)
    cfg = tiny_config(**changes)
    steps = cfg.steps("wearable")
    X = rng.standard_normal((40, steps, 3072 // steps)).astype(np.float32)
    y = rng.integers(0, 6, 40)
    kw = dict(stream=("t",), device=torch.device("cpu"), epochs=2, modality="wearable")
    a, b = fit(X, y, 6, cfg, **kw), fit(X, y, 6, cfg, **kw)
    for (k, va), vb in zip(a.net.state_dict().items(), b.net.state_dict().values(), strict=True):
        torch.testing.assert_close(va, vb, rtol=0, atol=0, msg=k)


def test_weight_average_keeps_the_moving_average_of_the_weights():
    """Three RMSprop steps w1, w2, w3 (one an epoch): the kept weights are the plain mean while
    the steps are fewer than 1 / (1 - d), then the moving average (never the random initial
    weights); the buffers are the trained net's; training itself is unchanged."""
    rng = np.random.default_rng(0)
    X = rng.standard_normal((12, 16, 192)).astype(np.float32)
    y = rng.integers(0, 6, 12)
    kw = dict(stream=("t",), device=torch.device("cpu"), modality="wearable")
    reading = dict(wearable_reading="summary", lstm_output="mean", batch_size=64)
    w = [dict(fit(X, y, 6, tiny_config(**reading), epochs=k, **kw).net.named_parameters()) for k in (1, 2, 3)]
    for d, expect in ((0.75, lambda n: (w[0][n] + w[1][n] + w[2][n]) / 3),  # 2 / 3 < d: the mean
                      (0.6, lambda n: 0.6 * (w[0][n] + w[1][n]) / 2 + 0.4 * w[2][n])):  # capped at d
        kept = fit(X, y, 6, tiny_config(**reading, weight_average=d), epochs=3, **kw).net
        for name, p in kept.named_parameters():
            assert not torch.equal(w[1][name], w[2][name]), name  # each step moved it
            torch.testing.assert_close(p, expect(name), msg=name)
    last = fit(X, y, 6, tiny_config(**reading), epochs=3, **kw).net
    bufs = dict(kept.named_buffers())
    assert bufs and all(torch.equal(bufs[n], b) for n, b in last.named_buffers())


def test_default_training_augments_wearable_windows_only():
    cfg = tiny_config()
    assert cfg.augments and not _only().augments
    X = np.random.default_rng(0).standard_normal((12, 10, 360)).astype(np.float32)  # camera reading
    y = np.arange(12) % 6
    kw = dict(stream=("t",), device=torch.device("cpu"), epochs=1)
    plain = fit(X, y, 6, _only(camera_steps=10), **kw).net.state_dict()
    camera = fit(X, y, 6, tiny_config(camera_steps=10), modality="camera", **kw).net.state_dict()
    for k, v in plain.items():
        torch.testing.assert_close(camera[k], v, rtol=0, atol=0, msg=k)


@pytest.mark.parametrize("changes,model,reading", [
    ({"model": "cnn", "cnn_channels": 8}, "cnn", (1024, 3)),
    ({"wearable_reading": "summary", "lstm_output": "mean"}, "lstm", (16, 192)),
    ({"model": "gb"}, "gb", (1024, 3)),
])
def test_train_ar_with_another_recognizer_writes_the_usual_cache_and_model(tmp_path, changes, model, reading):
    paths = _paths(tmp_path)
    write_windows(paths.processed / "wearable.h5", "wearable", participants=3, per_class=2)
    cfg = Settings(ar=tiny_config(**changes, modalities=("wearable",), epochs_max=2))
    out = runner.run_stage(ar.STAGE, cfg, paths=paths)
    assert out.action == "ran" and set(out.result.metrics["wearable"]) == {"grouped", "random"}
    with h5py.File(paths.ar_predictions) as f:
        proba = f["wearable/proba"][()]
    assert proba.shape == (36, 6) and np.isfinite(proba).all()
    rec = ar.load_recognizer(paths.ar_model("wearable"), expect_config=config.to_dict(cfg.ar))
    assert rec.model == model and (rec.steps, rec.features) == reading
    check = rec.info["check"]
    X = h5py.File(paths.processed / "wearable.h5")["X"][()][check["index"]]
    np.testing.assert_allclose(rec.predict_proba(X), np.asarray(check["proba"]), rtol=1e-5, atol=1e-6)


def test_the_units_grid_is_refused_for_the_cnn():
    with pytest.raises(ValueError, match="units grid searches the LSTM"):
        tiny_config(model="cnn", grid=True)


def test_the_step_summary_reads_wearable_windows_only():
    cfg = tiny_config(wearable_reading="summary", lstm_output="mean", camera_steps=10)
    rng = np.random.default_rng(0)
    kw = dict(stream=("t",), device=torch.device("cpu"), epochs=1)
    steps = cfg.steps("wearable")
    wearable = fit(rng.standard_normal((12, steps, 3072 // steps)).astype(np.float32), np.arange(12) % 6, 6, cfg,
                   modality="wearable", **kw).net
    camera = fit(rng.standard_normal((12, 10, 360)).astype(np.float32), np.arange(12) % 6, 6, cfg,
                 modality="camera", **kw).net
    assert (wearable.summary, wearable.lstm1.input_size, wearable.output) == (True, 36, "mean")
    assert (camera.summary, camera.lstm1.input_size, camera.output) == (False, 360, "mean")


def test_without_early_stopping_every_fit_trains_epochs_max_on_its_whole_fold(tmp_path):
    paths = _paths(tmp_path)
    write_windows(paths.processed / "wearable.h5", "wearable", participants=3, per_class=2)
    cfg = Settings(ar=tiny_config(modalities=("wearable",), epochs_max=3, early_stopping=False))
    assert runner.run_stage(ar.STAGE, cfg, paths=paths).action == "ran"
    with open(paths.reports / "ar" / "folds.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * cfg.ar.folds  # grouped and random, every fold 3 epochs, none chosen
    assert all((r["best_epoch"], r["epochs_trained"]) == ("3", "3") for r in rows)
    assert ar.load_recognizer(paths.ar_model("wearable")).info["epochs"] == 3
    report = (paths.reports / "ar" / "report.md").read_text()
    assert "wearable, grouped folds: trained for 3 epochs each (`early_stopping = false`)" in report
    with pytest.raises(ValueError, match="early_stopping: the trees keep scikit-learn's own stopping rule"):
        tiny_config(model="gb", early_stopping=False)
