"""The fused (numba) backend of ApproachVectorEnv gives bit-identical results to the numpy path."""

from __future__ import annotations

import numpy as np
import pytest
from approach_rl.sim import fused
from approach_rl.sim.config import SimConfig
from approach_rl.sim.last_step import HandoverStates
from approach_rl.sim.vector import ApproachVectorEnv

STATE_FIELDS = ("obs", "x", "y", "fx", "fy", "activity", "key", "t")


def _assert_same_step(out0, out1, where):
    for k in range(4):
        assert out0[k].dtype == out1[k].dtype and np.array_equal(out0[k], out1[k]), (where, k)
    i0, i1 = out0[4], out1[4]
    assert list(i0) == list(i1), where
    for key, v0 in i0.items():
        v1 = i1[key]
        if isinstance(v0, HandoverStates):
            for f in STATE_FIELDS:
                a, b = getattr(v0, f), getattr(v1, f)
                assert a.dtype == b.dtype and np.array_equal(a, b), (where, key, f)
        else:
            assert v0.dtype == v1.dtype and np.array_equal(v0, v1), (where, key)


def _compare(n, steps, seed, *, config=None, options=None, forward=0.55):
    pytest.importorskip("numba")
    envs = [ApproachVectorEnv(n, config=config, backend=b) for b in ("numpy", "numba")]
    assert [e.backend for e in envs] == ["numpy", "numba"]
    r0, r1 = (e.reset(seed=seed, options=options) for e in envs)
    assert np.array_equal(r0[0], r1[0])
    g = np.random.default_rng(seed)
    ended = 0
    for t in range(steps):
        acts = g.integers(0, 3, n)
        acts[g.random(n) < forward] = 0
        out0, out1 = envs[0].step(acts), envs[1].step(acts)
        _assert_same_step(out0, out1, t)
        ended += int((out0[4]["end_code"] != 0).sum())
    return ended


def test_numba_matches_numpy_over_thousands_of_steps():
    ended = _compare(64, 3000, 7)
    assert ended > 5_000  # thousands of auto-resets: start states' cos/sin compared too


@pytest.mark.parametrize("n", [1, 5])
def test_numba_matches_numpy_small_batches(n):
    assert _compare(n, 1500, 3) > 50


def test_numba_matches_numpy_every_end_reason_and_options():
    # literal r1, a narrow view and short episodes: every end code and the fixed-activity reset
    cfg = SimConfig(r1_distance_term="literal", fov_deg=30.0, max_steps=12)
    _compare(32, 800, 11, config=cfg, options={"activity": 4}, forward=0.4)
    _compare(6, 400, 12, options={"activity": [0, 1, 2, 3, 4, 5]})


def test_numba_rejects_bad_actions_like_numpy():
    pytest.importorskip("numba")
    env = ApproachVectorEnv(3, backend="numba")
    env.reset(seed=0)
    before = env._batch.x.copy()
    for bad in ([0, 1, 3], [0, -1, 0], [0, 1]):
        with pytest.raises(ValueError, match="actions"):
            env.step(np.array(bad))
    assert np.array_equal(env._batch.x, before)  # nothing moved


def test_backend_choice_and_numpy_fallback(monkeypatch):
    assert ApproachVectorEnv(2, backend="numpy").backend == "numpy"
    with pytest.raises(ValueError, match="backend"):
        fused.resolve_backend("fortran")
    monkeypatch.setenv("APPROACH_RL_SIM_BACKEND", "numpy")
    assert ApproachVectorEnv(2).backend == "numpy"
    # numba not importable: "auto" falls back to numpy, "numba" says why it cannot
    monkeypatch.delenv("APPROACH_RL_SIM_BACKEND")
    monkeypatch.setattr(fused, "_kernels", None)
    monkeypatch.setattr(fused, "_import_error", ImportError("No module named 'numba'"))
    assert fused.resolve_backend("auto") == "numpy"
    env = ApproachVectorEnv(4)
    assert env.backend == "numpy"
    env.reset(seed=1)
    env.step(np.zeros(4, int))
    with pytest.raises(ImportError, match="numba"):
        fused.resolve_backend("numba")


def test_batch_fields_get_their_own_memory_before_the_noalias_kernel():
    # the kernel is compiled with numba's noalias flag: overlapping fields must be copied
    from dataclasses import fields

    from approach_rl.sim import core

    world = core.World.build()
    b, _, _, _ = core.start(world, np.arange(6, dtype=np.uint64))
    shared = np.arange(12.0)
    b.x, b.y = shared[:6], shared[3:9]  # overlapping views
    b.fx = np.asfortranarray(np.ones((6, 2)))[:, 0]  # not contiguous
    before = {f.name: getattr(b, f.name).copy() for f in fields(b)}
    fused._own_memory(b)
    arrays = [getattr(b, f.name) for f in fields(b)]
    assert all(a.flags.c_contiguous for a in arrays)
    assert not any(np.may_share_memory(a, c) for i, a in enumerate(arrays) for c in arrays[i + 1:])
    assert all(np.array_equal(getattr(b, k), v) for k, v in before.items())
