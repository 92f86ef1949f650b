from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from approach_rl import ACTIVITIES
from approach_rl.sim import END_REASONS
from approach_rl.sim.approach_env import ApproachEnv
from approach_rl.sim.last_step import HandoverStates, apply_last_step
from approach_rl.sim.last_step_env import LastStepEnv
from approach_rl.sim.navigator import scripted_actions
from approach_rl.sim.vector import ApproachVectorEnv, LastStepVectorEnv


def _actions(steps: int, n: int) -> np.ndarray:
    g = np.random.default_rng(0)
    acts = g.integers(0, 3, size=(steps, n))
    acts[g.random((steps, n)) < 0.55] = 0  # mostly forward: episodes end in every way
    return acts


def _close(a, b) -> None:
    # numpy's arctan2/sin/cos may take a SIMD loop on a batch and a scalar one on one row
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_twin_matches_single_env_on_same_seeds_and_actions():
    n, steps, seed = 5, 150, 40
    acts = _actions(steps, n)
    vec = ApproachVectorEnv(n)
    v_obs0, _ = vec.reset(seed=seed)
    trace = [vec.step(acts[t]) for t in range(steps)]
    ended = 0
    for i in range(n):
        env = ApproachEnv()
        obs, _ = env.reset(seed=seed + i)
        _close(obs, v_obs0[i])
        for t in range(steps):
            obs, r, term, trunc, info = env.step(int(acts[t, i]))
            if term or trunc:
                obs, _ = env.reset()  # the twin's auto-reset: the same next episode
                ended += 1
            v_obs, v_r, v_term, v_trunc, v_info = trace[t]
            _close(obs, v_obs[i])
            _close(r, v_r[i])
            assert term == v_term[i] and trunc == v_trunc[i], (i, t)
            assert info["end_reason"] == END_REASONS[v_info["end_code"][i]] == v_info["end_reason"][i], (i, t)
            assert info["activity_name"] == v_info["activity_name"][i] == ACTIVITIES[info["activity"]]
            _close([info["distance"], info["A"], info["disengagement"]],
                   [v_info["distance"][i], v_info["A"][i], v_info["disengagement"][i]])
    assert ended > 10


def test_last_step_twin_matches_single_env():
    n, seed = 4, 11
    vec = LastStepVectorEnv(n)
    v_obs0, _ = vec.reset(seed=seed)
    acts = np.array([0, 1, 2, 3])
    trace = [vec.step(acts) for _ in range(3)]
    for i in range(n):
        env = LastStepEnv()
        obs, _ = env.reset(seed=seed + i)
        _close(obs, v_obs0[i])
        for v_obs, v_r, v_term, _, v_info in trace:
            final, r, term, _, info = env.step(int(acts[i]))
            _close(r, v_r[i])
            assert term and v_term[i]
            assert info["end_reason"] == END_REASONS[v_info["end_code"][i]] == v_info["end_reason"][i]
            _close(final, v_info["final_obs"][i])
            obs, _ = env.reset()
            _close(obs, v_obs[i])


def test_same_step_autoreset_and_final_state():
    vec = ApproachVectorEnv(64)
    obs, _ = vec.reset(seed=0)
    for _ in range(40):
        prev = obs
        obs, r, term, trunc, info = vec.step(scripted_actions(obs))
        ended = np.flatnonzero(info["end_code"] != 0)
        if ended.size:
            break
    assert ended.size
    assert set(info) >= {"end_code", "activity", "distance", "A", "disengagement", "final_obs"}
    assert all(isinstance(v, np.ndarray) for v in info.values() if not isinstance(v, dict))
    assert np.array_equal(info["_final_obs"], info["end_code"] != 0)
    assert all(o is None for o in info["final_obs"][info["end_code"] == 0])
    final = np.stack(info["final_obs"][ended])
    # the returned row is already the next episode's first observation
    assert not np.array_equal(final, obs[ended])
    assert np.allclose(final[:, 0], info["distance"][ended], atol=1e-5)
    states = vec.final_state.take(ended)
    assert isinstance(states, HandoverStates) and len(states) == ended.size
    assert np.allclose(states.distance, info["distance"][ended])
    # a last step of 0 m from a successful handover is a success
    ok = info["end_code"][ended] == 1
    out = apply_last_step(states.take(np.flatnonzero(ok)), np.zeros(int(ok.sum()), int), world=vec.world)
    assert out["success"].all()
    assert prev.shape == obs.shape
    # rows where nothing ended are zero (Gymnasium's convention), the ended rows' activity is kept
    fs = vec.final_state
    running = np.flatnonzero(info["end_code"] == 0)
    assert len(fs) == 64 and np.all(fs.x[running] == 0) and np.all(fs.key[running] == 0)
    assert np.array_equal(fs.activity[ended], info["activity"][ended])
    assert np.array_equal(fs.obs[ended], final) and np.all(fs.obs[running] == 0)


def test_vector_info_is_arrays_and_obs_in_space():
    vec = ApproachVectorEnv(16)
    obs, _ = vec.reset(seed=5)
    for _ in range(30):
        obs, r, term, trunc, info = vec.step(vec.action_space.sample())
        assert vec.observation_space.contains(obs)
        assert info["end_code"].dtype == np.int64 and info["end_code"].shape == (16,)
        assert r.shape == term.shape == trunc.shape == (16,)


def _sync(env_fn, n):
    return gym.vector.SyncVectorEnv([env_fn] * n, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)


def _assert_same_info(ours: dict, theirs: dict, keys, path="info") -> None:
    for k in keys:
        a, b = ours[k], theirs[k]
        assert np.array_equal(ours[f"_{k}"], theirs[f"_{k}"]), f"{path}[_{k}]"
        if isinstance(b, dict):
            _assert_same_info(a, b, [j for j in b if not j.startswith("_")], f"{path}[{k}]")
            assert set(a) == set(b), f"{path}[{k}]"
            continue
        assert a.dtype == b.dtype and a.shape == b.shape, (path, k, a.dtype, b.dtype)
        for x, y in zip(a, b, strict=True):
            if y is None or isinstance(y, str):
                assert x == y, (path, k)
            else:
                _close(x, y)


@pytest.mark.parametrize("which", ["approach", "last_step"])
def test_info_layout_is_sync_vector_envs_same_step_layout(which):
    """final_obs, final_info and their masks are exactly what gymnasium's SyncVectorEnv
    (autoreset_mode=SAME_STEP) builds over the single envs; so are the top-level keys of rows
    that did not end (ended rows describe the ended step there, see sim.vector)."""
    n, seed = 6, 3
    if which == "approach":
        vec, single, steps = ApproachVectorEnv(n), ApproachEnv, 60
    else:
        vec, single, steps = LastStepVectorEnv(n), LastStepEnv, 3
    sync = _sync(single, n)
    obs, info = vec.reset(seed=seed)
    s_obs, s_info = sync.reset(seed=[seed + i for i in range(n)])
    _close(obs, s_obs)
    _assert_same_info(info, s_info, [k for k in s_info if not k.startswith("_")])
    acts = _actions(steps, n) if which == "approach" else np.tile(np.arange(4) % 4, (steps, 2))[:, :n]
    ended_steps = 0
    for t in range(steps):
        obs, r, term, trunc, info = vec.step(acts[t])
        s_obs, s_r, s_term, s_trunc, s_info = sync.step(acts[t])
        _close(obs, s_obs)
        _close(r, s_r)
        assert np.array_equal(term, s_term) and np.array_equal(trunc, s_trunc)
        assert ("final_obs" in info) == ("final_obs" in s_info)
        if "final_obs" in s_info:
            ended_steps += 1
            _assert_same_info(info, s_info, ["final_obs", "final_info"])
        running = ~(term | trunc)
        for k in (k for k in s_info if not k.startswith("_") and not k.startswith("final")):
            assert np.array_equal(info[f"_{k}"], s_info[f"_{k}"])
            a, b = info[k][running], s_info[k][running]
            assert a.dtype == b.dtype
            if a.dtype == object:
                assert list(a) == list(b)
            else:
                _close(a, b)
    assert ended_steps >= 3


@pytest.mark.parametrize("n", [1, 7])
def test_a_reset_after_steps_replays_a_fresh_env_and_fixes_the_activity(n):
    # the twin starts each env's next episode ahead: a later reset (new seed, fixed activity)
    # must start them again, not hand out episodes started for the old seed
    acts = _actions(120, n)
    used = ApproachVectorEnv(n)
    used.reset(seed=3)
    for t in range(40):
        used.step(acts[t])
    fresh = ApproachVectorEnv(n)
    for env in (used, fresh):
        env.reset(seed=11, options={"activity": 4})
    ended = 0
    for t in range(120):
        a, b = used.step(acts[t]), fresh.step(acts[t])
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
        assert (a[4]["activity"] == 4).all() and (a[4]["activity_name"] == ACTIVITIES[4]).all()
        ended += int((a[2] | a[3]).sum())
    assert ended > n  # auto-resets happened, each with the fixed activity
    # a reset without options frees the activity again
    used.reset(seed=11)
    seen = set()
    for t in range(120):
        seen |= set(used.step(acts[t])[4]["activity"].tolist())
    assert len(seen) > 1
