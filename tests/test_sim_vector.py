from __future__ import annotations

import numpy as np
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
        assert np.array_equal(obs, v_obs0[i])
        for t in range(steps):
            obs, r, term, trunc, info = env.step(int(acts[t, i]))
            if term or trunc:
                obs, _ = env.reset()  # the twin's auto-reset: the same next episode
                ended += 1
            v_obs, v_r, v_term, v_trunc, v_info = trace[t]
            assert np.array_equal(obs, v_obs[i]), (i, t)
            assert r == v_r[i] and term == v_term[i] and trunc == v_trunc[i], (i, t)
            assert info["end_reason"] == END_REASONS[v_info["end_code"][i]], (i, t)
            assert info["distance"] == v_info["distance"][i] and info["A"] == v_info["A"][i]
            assert info["disengagement"] == v_info["disengagement"][i]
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
        assert np.array_equal(obs, v_obs0[i])
        for v_obs, v_r, v_term, _, v_info in trace:
            _, r, term, _, info = env.step(int(acts[i]))
            assert r == v_r[i] and term and v_term[i]
            assert info["end_reason"] == END_REASONS[v_info["end_code"][i]]
            obs, _ = env.reset()
            assert np.array_equal(obs, v_obs[i])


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
    assert set(info) >= {"end_code", "activity", "distance", "A", "disengagement", "final_obs", "final_state"}
    final = info["final_obs"][ended]
    # the returned row is already the next episode's first observation
    assert not np.array_equal(final, obs[ended])
    assert np.allclose(final[:, 0], info["distance"][ended], atol=1e-5)
    states = info["final_state"].take(ended)
    assert isinstance(states, HandoverStates) and len(states) == ended.size
    assert np.allclose(states.distance, info["distance"][ended])
    # a last step of 0 m from a successful handover is a success
    ok = info["end_code"][ended] == 1
    out = apply_last_step(states.take(np.flatnonzero(ok)), np.zeros(int(ok.sum()), int), world=vec.world)
    assert out["success"].all()
    assert prev.shape == obs.shape
    # rows where nothing ended are zero (Gymnasium's convention), the ended rows' activity is kept
    fs = info["final_state"]
    running = np.flatnonzero(info["end_code"] == 0)
    assert len(fs) == 64 and np.all(fs.x[running] == 0) and np.all(fs.key[running] == 0)
    assert np.array_equal(fs.activity[ended], info["activity"][ended])
    assert fs.obs is info["final_obs"]


def test_vector_info_is_arrays_and_obs_in_space():
    vec = ApproachVectorEnv(16)
    obs, _ = vec.reset(seed=5)
    for _ in range(30):
        obs, r, term, trunc, info = vec.step(vec.action_space.sample())
        assert vec.observation_space.contains(obs)
        assert info["end_code"].dtype == np.int64 and info["end_code"].shape == (16,)
        assert r.shape == term.shape == trunc.shape == (16,)
