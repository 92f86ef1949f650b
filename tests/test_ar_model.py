from __future__ import annotations

import numpy as np
import pytest
import torch
from approach_rl import ACTIVITIES, errors
from approach_rl.ar.data import as_sequence, reading
from approach_rl.ar.model import ArNet, Recognizer, load_recognizer


def _recognizer(modality: str = "wearable", steps: int = 16) -> Recognizer:
    _, features = reading(modality, steps)
    net = ArNet(features, (8, 6), len(ACTIVITIES))
    net.init_weights(torch.Generator().manual_seed(0))
    return Recognizer(net, modality=modality, activities=ACTIVITIES, config={"units": [8, 6]},
                      steps=steps, features=features)


def test_readings_and_network_output_shapes():
    assert reading("wearable", 1024) == (1024, 3)
    assert reading("wearable", 128) == (128, 24)
    assert reading("camera", 100) == (100, 36)
    assert reading("camera", 25) == (25, 144)
    net = ArNet(24, (52, 46), 6)
    assert net(torch.zeros(5, 128, 24)).shape == (5, 6)
    X = np.arange(2 * 3072, dtype=np.float32).reshape(2, 3072)
    seq = as_sequence(X, 128, 24)
    # sample-major: step 0 holds samples 0..7, i.e. the first 24 floats
    np.testing.assert_array_equal(seq[0, 0], X[0, :24])


@pytest.mark.parametrize("modality,steps", [("wearable", 100), ("camera", 30)])
def test_reading_must_divide_the_samples(modality, steps):
    with pytest.raises(ValueError, match=f"{modality}_steps: expected a divisor"):
        reading(modality, steps)


@pytest.mark.parametrize("modality", ["wearable", "camera"])
def test_predict_proba_shapes(modality):
    rec = _recognizer(modality, 10 if modality == "camera" else 16)
    X = np.random.default_rng(0).standard_normal((7, 3072 if modality == "wearable" else 3600)).astype(np.float32)
    p = rec.predict_proba(X)
    assert p.shape == (7, 6) and p.dtype == np.float32
    np.testing.assert_allclose(p.sum(axis=1), 1.0, rtol=1e-5)
    # one window alone takes another matmul path: equal to float32 rounding, not bitwise
    np.testing.assert_allclose(rec.predict_proba(X[0]), p[:1], rtol=1e-5)
    np.testing.assert_array_equal(rec.predict_proba(X.reshape(7, rec.steps, rec.features)), p)
    with pytest.raises(ValueError, match="expected windows of shape"):
        rec.predict_proba(X[:, :100])


def test_save_load_round_trip(tmp_path):
    rec = _recognizer()
    X = np.random.default_rng(1).standard_normal((3, 3072)).astype(np.float32)
    path = rec.save(tmp_path / "ar_wearable.pt")
    back = load_recognizer(path)
    assert back.activities == ACTIVITIES and back.modality == "wearable" and back.config == {"units": [8, 6]}
    np.testing.assert_array_equal(back.predict_proba(X), rec.predict_proba(X))


def test_load_rejects_foreign_files_and_other_configs(tmp_path):
    with pytest.raises(errors.MissingArtifactError, match="run `approach-rl train-ar` first"):
        load_recognizer(tmp_path / "absent.pt")
    junk = tmp_path / "junk.pt"
    junk.write_text("not a model")
    with pytest.raises(errors.InputError, match="junk.pt: expected an activity recognizer"):
        load_recognizer(junk)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(2)}, other)
    with pytest.raises(errors.InputError, match="other.pt: expected an activity recognizer"):
        load_recognizer(other)
    path = _recognizer().save(tmp_path / "ar_wearable.pt")
    with pytest.raises(errors.InputError, match=r"different \[ar\] config \(units differ\)"):
        load_recognizer(path, expect_config={"units": [52, 46]})
    # where the fits ran is no difference: train-ar calls the model up to date after them too
    stored = load_recognizer(path).config
    load_recognizer(path, expect_config={**stored, "fold_workers": 7, "grid_workers": 3})


def test_the_ar_report_names_the_model_it_trained():
    from approach_rl.ar.report import _model_text

    base = {"units": [52, 46], "wearable_steps": 32, "camera_steps": 50, "cnn_channels": 64}
    assert _model_text({**base, "model": "lstm"}).startswith("Two stacked LSTMs (52 and 46 units)")
    assert "gradient-boosted trees" in _model_text({**base, "model": "gb"}) and "LSTM" not in _model_text({**base, "model": "gb"})
    assert _model_text({**base, "model": "cnn"}).startswith("A 1D convolutional net (64 channels)")


def test_device_auto_and_cuda_without_a_gpu():
    from approach_rl.ar.train import resolve_device

    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(errors.ConfigError, match="cuda requested but torch sees no CUDA device"):
            resolve_device("cuda")


def test_step_summary_of_known_signals():
    from approach_rl.ar.model import SUMMARY_FEATURES, step_summary

    t = np.arange(32) / 32.0  # one 32-sample step at 32 Hz
    x = np.sin(2 * np.pi * 2.0 * t)  # 2 Hz on x: bins 1-4, the first band
    xyz = np.stack([x, np.zeros(32), np.ones(32)], axis=1)  # y still, z at 1 g
    s = step_summary(torch.as_tensor(xyz.reshape(1, 1, 96), dtype=torch.float32))[0, 0].numpy()
    assert s.shape == (SUMMARY_FEATURES,) == (36,)
    mean, std, lo, hi, change = (s[4 * i : 4 * i + 4] for i in range(5))
    bands = s[20:].reshape(4, 4)  # band-major: band b of x, y, z, magnitude at 20 + 4 b
    np.testing.assert_allclose(mean[:3], [0, 0, 1], atol=1e-6)
    np.testing.assert_allclose(std[:3], [np.sqrt(0.5), 0, 0], atol=1e-5)  # population std
    np.testing.assert_allclose([lo[0], hi[0], lo[2], hi[2]], [-1, 1, 1, 1], atol=1e-2)
    assert abs(change[0] - 0.25) < 0.01 and change[1] == change[2] == 0  # ~ step 4 pi / 32 x mean |cos| 2 / pi
    assert bands[0, 0] > 5 and np.all(bands[1:, 0] < 1e-3)  # x's power in the 0-4 Hz band only
    np.testing.assert_allclose(bands[:, 1:3], 0, atol=1e-6)  # y, z constant: no power


def test_summary_reading_standardises_its_36_statistics_and_survives_the_model_file(tmp_path):
    net = ArNet(96, (8, 6), len(ACTIVITIES), summary=True, output="mean")
    net.init_weights(torch.Generator().manual_seed(0))
    X = np.random.default_rng(2).standard_normal((20, 32, 96)).astype(np.float32)
    net.fit_standardisation(X)
    assert net.mean.shape == (36,) and net.lstm1.input_size == 36
    z = (net.net_inputs(torch.as_tensor(X)) - net.mean) / net.scale
    np.testing.assert_allclose(z.reshape(-1, 36).mean(0).numpy(), 0, atol=1e-4)
    rec = Recognizer(net, modality="wearable", activities=ACTIVITIES, config={}, steps=32, features=96)
    back = load_recognizer(rec.save(tmp_path / "ar_wearable.pt"))
    assert (back.net.summary, back.net.output) == (True, "mean")
    np.testing.assert_array_equal(back.predict_proba(X), rec.predict_proba(X))


def test_model_files_from_before_the_summary_load_as_samples_and_last_step(tmp_path):
    from approach_rl import atomic

    rec = _recognizer()
    path = rec.save(tmp_path / "ar_wearable.pt")
    blob = atomic.read_torch(path, "a recognizer")
    del blob["summary"], blob["output"]
    torch.save(blob, path)
    back = load_recognizer(path)
    assert (back.net.summary, back.net.output) == (False, "last")
    X = np.random.default_rng(3).standard_normal((2, 3072)).astype(np.float32)
    np.testing.assert_array_equal(back.predict_proba(X), rec.predict_proba(X))


def test_the_summary_needs_eight_samples_a_step():
    from approach_rl.ar.config import ArConfig

    with pytest.raises(ValueError, match="at least 8 samples a step.*wearable_steps = 256 leaves 4"):
        ArConfig(wearable_steps=256, wearable_reading="summary")
    assert ArConfig(wearable_steps=256).wearable_steps == 256  # the samples reading has no minimum
    assert ArConfig(wearable_steps=256, wearable_reading="summary", model="cnn").model == "cnn"
