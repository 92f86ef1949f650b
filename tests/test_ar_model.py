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


def test_device_auto_and_cuda_without_a_gpu():
    from approach_rl.ar.train import resolve_device

    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(errors.ConfigError, match="cuda requested but torch sees no CUDA device"):
            resolve_device("cuda")
