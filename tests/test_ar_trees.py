"""[ar] model = "gb": window features and scikit-learn's boosted trees held as tensors, so the
model file is weights only and predicts what the fitted estimator would."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
import torch
from _ar_data import tiny_config
from approach_rl.ar.features import window_features
from approach_rl.ar.model import Recognizer, load_recognizer
from approach_rl.ar.trees import TreeNet, fit_trees, from_sklearn


@pytest.fixture
def gbc():
    """scikit-learn's classifier, for the tests that fit trees (they skip without the gb
    extra). Imported here, not at the top: it is 2.5 s of every xdist worker's collection, and
    the feature tests need no scikit-learn."""
    return pytest.importorskip("sklearn.ensemble").HistGradientBoostingClassifier


def _numpy_features(X: np.ndarray) -> np.ndarray:
    """The 52 wearable features written out in numpy, as the feature baselines were first
    computed (bench/bench_ar_real.py before the option existed)."""
    xyz = X.reshape(len(X), -1, 3).astype(np.float64)
    sig = np.concatenate([xyz, np.linalg.norm(xyz, axis=2, keepdims=True)], axis=2)
    stats = [sig.mean(1), sig.std(1), *np.percentile(sig, [10, 50, 90], axis=1)]
    power = np.abs(np.fft.rfft(sig - sig.mean(1, keepdims=True), axis=1)) ** 2
    freq = np.fft.rfftfreq(sig.shape[1], 1 / 32.0)
    edges = np.linspace(0, 16, 9)
    bands = [np.log1p(power[:, (freq > lo) & (freq <= hi)].sum(1)) for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    return np.concatenate(stats + bands, axis=1)


def test_wearable_features_are_the_baselines_features():
    X = np.random.default_rng(0).normal(size=(7, 3072)).astype(np.float32)
    got = window_features(torch.as_tensor(X.reshape(7, 1024, 3)), accelerometer=True).numpy()
    np.testing.assert_allclose(got, _numpy_features(X), rtol=1e-12, atol=1e-12)


def test_camera_features_per_coordinate():
    x = torch.arange(10, dtype=torch.float64).repeat(2, 1)[:, :, None].expand(2, 10, 36)  # a ramp
    f = window_features(x, accelerometer=False)
    assert f.shape == (2, 6 * 36)
    np.testing.assert_allclose(f[0, :36], 4.5)  # mean
    np.testing.assert_allclose(f[0, 3 * 36:4 * 36], 4.5)  # median
    np.testing.assert_allclose(f[0, 5 * 36:], 1.0)  # mean absolute change


@pytest.mark.parametrize("classes", [(0, 1, 2, 3, 4, 5), (1, 3, 4), (2, 5)])
def test_trees_predict_what_scikit_learn_predicts(gbc, classes):
    rng = np.random.default_rng(1)
    F = rng.normal(size=(300, 12))
    y = rng.choice(classes, 300)
    F[:, 0] += y  # some signal
    F[::7, 3] = np.nan  # missing values take scikit-learn's learned side
    clf = gbc(max_iter=15, random_state=0).fit(F, y)
    net = from_sklearn(clf, 6, accelerometer=False)
    p = torch.softmax(net.logits_of(torch.as_tensor(F)).double(), 1).numpy()
    np.testing.assert_allclose(p[:, list(classes)], clf.predict_proba(F), atol=1e-6)
    absent = [c for c in range(6) if c not in classes]
    assert not absent or p[:, absent].max() < 1e-10


@pytest.mark.usefixtures("gbc")
def test_a_tree_model_file_round_trips_as_weights(tmp_path):
    rng = np.random.default_rng(2)
    X = rng.normal(size=(60, 1024, 3)).astype(np.float32)
    y = np.arange(60) % 6
    X[:, :, 0] += y[:, None]
    net, history = fit_trees(X, y, 6, accelerometer=True, seed=0, iterations=20)
    assert len(history["train_loss"]) == 20 and history["train_loss"][-1] < history["train_loss"][0]
    rec = Recognizer(net, modality="wearable", activities=tuple("ABCDEF"), config={}, steps=1024, features=3)
    back = load_recognizer(rec.save(tmp_path / "ar_wearable.pt"))  # torch.load(weights_only=True)
    assert back.model == "gb" and isinstance(back.net, TreeNet)
    np.testing.assert_array_equal(back.predict_proba(X.reshape(60, -1)), rec.predict_proba(X.reshape(60, -1)))
    assert back.predict_proba(np.zeros((0, 3072), np.float32)).shape == (0, 6)
    assert (back.predict(X.reshape(60, -1)) == y).mean() > 0.9


def test_features_of_no_windows():
    assert window_features(torch.zeros(0, 1024, 3), accelerometer=True).shape[0] == 0


def test_gb_without_scikit_learn_says_how_to_install_it(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "sklearn" else real(name, *a))
    with pytest.raises(ValueError, match=r"pip install 'approach-rl\[gb\]'"):
        tiny_config(model="gb")


@pytest.mark.usefixtures("gbc")
def test_a_tree_file_pointing_outside_its_arrays_is_refused_in_one_line(tmp_path):
    from approach_rl import errors

    rng = np.random.default_rng(3)
    X = rng.normal(size=(30, 1024, 3)).astype(np.float32)
    net, _ = fit_trees(X, np.arange(30) % 6, 6, accelerometer=True, seed=0, iterations=2)
    path = Recognizer(net, modality="wearable", activities=tuple("ABCDEF"), config={}, steps=1024,
                      features=3).save(tmp_path / "ar_wearable.pt")
    blob = torch.load(path, weights_only=True)
    blob["state_dict"]["feature"][0, 0] = 999  # there are 52 features
    torch.save(blob, path)
    with pytest.raises(errors.InputError, match=r"ar_wearable.pt: weights do not match .*feature indices outside 0..51"):
        load_recognizer(path)
