from __future__ import annotations

import h5py
import numpy as np
import pytest
from approach_rl.errors import InputError, MissingArtifactError
from approach_rl.sim.approach_env import ApproachEnv
from approach_rl.sim.predictions import PredictionPools


def _write(path, n=60, drop=None):
    g = np.random.default_rng(0)
    with h5py.File(path, "w") as f:
        for m, shift in (("wearable", 0.0), ("camera", 0.5)):
            y = np.arange(n) % 6
            if drop is not None and m == "camera":
                y[y == drop] = (drop + 1) % 6
            p = g.dirichlet(np.ones(6), size=n).astype(np.float32)
            p[:, 0] = shift  # tag the modality in column 0
            f.create_dataset(f"{m}/proba", data=p)
            f.create_dataset(f"{m}/y", data=y)
            f.create_dataset(f"{m}/participant", data=np.array(["a"] * n, dtype=object), dtype=h5py.string_dtype())
            f.create_dataset(f"{m}/fold", data=np.zeros(n, int))
    return path


def test_pools_from_cache_and_draws_pick_the_activity(tmp_path):
    path = _write(tmp_path / "ar_predictions.h5")
    pools = PredictionPools.load(path)
    assert pools.count.sum() == 120 and (pools.count == 10).all()
    with h5py.File(path, "r") as f:
        rows = {m: (f[m]["proba"][()], f[m]["y"][()]) for m in ("camera", "wearable")}
    env = ApproachEnv(predictions=path)
    for seed in range(30):
        k = seed % 6
        obs, info = env.reset(seed=seed, options={"activity": k})
        m = "wearable" if info["distance"] > 2.5 else "camera"
        proba, y = rows[m]
        assert any(np.array_equal(obs[6:], p) for p in proba[y == k])


def test_pool_errors(tmp_path):
    with pytest.raises(MissingArtifactError, match="train-ar"):
        PredictionPools.load(tmp_path / "none.h5")
    with pytest.raises(InputError, match="camera: expected rows for every activity, got none for TV"):
        PredictionPools.load(_write(tmp_path / "drop.h5", drop=2))
    with pytest.raises(InputError, match=r"expected proba \(N, 6\)"):
        PredictionPools.from_arrays(
            {"camera": (np.zeros((3, 5)), np.zeros(3)), "wearable": (np.zeros((3, 6)), np.zeros(3))}, source="x"
        )


def test_a_cache_of_other_activities_is_refused(tmp_path):
    # the user model and P2's inputs are the paper's six by position: a reordered [ingest]
    # activities list used to drive PC's stopping range with Phone's windows, silently
    path = _write(tmp_path / "ar_predictions.h5")
    with h5py.File(path, "a") as f:
        f["camera"].attrs["activities"] = ["pc", "phone", "tv", "coffee", "iron", "couch"]
        f["wearable"].attrs["activities"] = ["Phone", "PC", "TV", "Coffee", "Iron", "Couch"]
    with pytest.raises(InputError, match=r"wearable: expected predictions for the paper's activities PC, Phone, "
                       r"TV, Coffee, Iron, Couch in this order, got Phone, PC"):
        PredictionPools.load(path)
    with h5py.File(path, "a") as f:
        f["wearable"].attrs["activities"] = ["PC", "Phone", "TV", "Coffee", "Iron", "Couch"]
    assert PredictionPools.load(path).count.sum() == 120  # case does not matter


def test_stand_in_accuracy_near_the_papers():
    pools = PredictionPools.stand_in()
    for m, (lo, hi) in enumerate([(0.88, 0.98), (0.93, 1.0)]):  # camera ~93%, wearable ~97%
        block = pools.proba[pools.start[m, 0] : pools.start[m, 0] + pools.count[m].sum()]
        y = np.repeat(np.arange(6), pools.count[m])
        acc = (block.argmax(1) == y).mean()
        assert lo < acc < hi
