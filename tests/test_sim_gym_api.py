"""The vector envs against Gymnasium's conventions where a library relies on them (review)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from approach_rl.sim.approach_env import ApproachEnv
from approach_rl.sim.vector import ApproachVectorEnv, LastStepVectorEnv
from gymnasium.vector import AutoresetMode, SyncVectorEnv


def _sync(n: int) -> SyncVectorEnv:
    return SyncVectorEnv([ApproachEnv for _ in range(n)], autoreset_mode=AutoresetMode.SAME_STEP)


def _steps(env, k: int, seed: int = 0):
    g = np.random.default_rng(seed)
    for _ in range(k):
        env.step(g.integers(0, 3, env.num_envs))


def test_a_reset_without_a_seed_continues_each_envs_episodes():
    # it drew fresh seeds, so a second reset (SB3's learn() makes one) matched nothing
    vec, sync = ApproachVectorEnv(3), _sync(3)
    for seed in (10, [4, None, 6]):
        a, _ = vec.reset(seed=seed)  # [4, None, 6]: env 1 goes on with its own episodes
        b, _ = sync.reset(seed=seed)
        assert np.allclose(a, b, atol=1e-5)
        _steps(vec, 7)
        _steps(sync, 7)
        for _ in range(2):
            a, _ = vec.reset()
            b, _ = sync.reset()
            assert np.allclose(a, b, atol=1e-5)


def test_actions_that_are_not_integers_are_refused():
    for env in (ApproachVectorEnv(2), LastStepVectorEnv(2)):
        env.reset(seed=0)
        for bad in ([0.4, 1.9], ["0", "1"], [0, 9]):
            with pytest.raises(ValueError, match="expected 2 integers"):
                env.step(bad)
        env.step(np.array([0, 1], dtype=np.int32))


def test_info_is_arrays_only_so_gymnasiums_info_wrappers_work():
    env = gym.wrappers.vector.DictInfoToList(ApproachVectorEnv(8))
    env.reset(seed=0)
    ended = 0
    assert env.unwrapped.final_state is None  # nothing has ended yet
    for _ in range(60):
        _, _, term, trunc, infos = env.step(np.zeros(8, dtype=np.int64))
        ended += int((term | trunc).sum())
        assert len(infos) == 8
        # the ended rows' states of this step, or None: never an earlier step's
        assert (env.unwrapped.final_state is not None) == bool((term | trunc).any())
    assert ended  # the wrapper met steps where episodes ended


def test_unsupported_options_and_render_modes_are_refused():
    vec = ApproachVectorEnv(3)
    with pytest.raises(ValueError, match="options: expected 'activity' and 'keep_activity', got reset_mask"):
        vec.reset(seed=0, options={"reset_mask": np.array([True, False, False])})
    with pytest.raises(ValueError, match="render_mode: the vector envs render nothing"):
        ApproachVectorEnv(2, render_mode="human")


def test_keep_activity_false_holds_for_the_resets_episodes_only():
    vec = ApproachVectorEnv(16)
    _, info = vec.reset(seed=0, options={"activity": 2, "keep_activity": False})
    assert (info["activity"] == 2).all()
    later = set()
    for _ in range(60):
        _, _, _, _, info = vec.step(np.zeros(16, dtype=np.int64))
        later |= set(info["activity"].tolist())
    assert later - {2}  # the auto-resets drew their own


def test_last_step_make_vec_accepts_max_episode_steps():
    env = gym.make_vec("approach_rl/LastStep-v0", num_envs=2, vectorization_mode="vector_entry_point",
                       max_episode_steps=5)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, 12)


def test_sb3_rows_carry_step_info_and_per_row_activities():
    pytest.importorskip("stable_baselines3")
    from approach_rl.sim.sb3 import make_vec_env

    venv = make_vec_env(n_envs=3, seed=0, monitor=False)  # VecMonitor keeps reset_infos of its own
    venv.set_options([{"activity": 0}, {"activity": 3}, {"activity": 5}])
    venv.reset()
    assert [r["activity"] for r in venv.reset_infos] == [0, 3, 5]
    seen = set()
    for _ in range(80):
        venv.step_async(np.zeros(3, dtype=np.int64))
        _, _, dones, infos = venv.step_wait()
        assert all("distance" in r and "TimeLimit.truncated" in r for r in infos)
        for i in np.flatnonzero(dones):
            assert "terminal_observation" in infos[i] and "is_success" in infos[i]
        seen |= {r["activity"] for r in infos}
    assert len(seen) > 3  # options held for one reset: the auto-resets drew activities
    venv.set_options([{"activity": 0}, {}, {}])
    with pytest.raises(ValueError, match="give every row an activity, or none"):
        venv.reset()


def test_a_refused_reset_leaves_the_env_as_it_was():
    # the seeds and episode counters used to change before the options were checked
    a, b = ApproachVectorEnv(3), ApproachVectorEnv(3)
    for env in (a, b):
        env.reset(seed=0)
        _steps(env, 3)
    with pytest.raises(ValueError, match="reset_mask"):
        a.reset(seed=5, options={"reset_mask": np.ones(3, dtype=bool)})
    with pytest.raises(ValueError, match="activity must be in 0..5"):
        a.reset(seed=5, options={"activity": 9})
    assert np.array_equal(a.reset()[0], b.reset()[0])


def test_sb3_reset_infos_follow_the_auto_resets_as_dummy_vec_env_does():
    # they used to keep the explicit reset's info for the whole run
    pytest.importorskip("stable_baselines3")
    from approach_rl.sim.sb3 import make_vec_env

    venv = make_vec_env(n_envs=3, seed=0, monitor=False)
    venv.reset()
    singles = [ApproachEnv() for _ in range(3)]
    for i, env in enumerate(singles):
        _, info = env.reset(seed=i)
        assert venv.reset_infos[i]["activity"] == info["activity"]
    refreshed = 0
    for _ in range(60):
        venv.step_async(np.zeros(3, dtype=np.int64))
        _, _, dones, _ = venv.step_wait()
        for env in singles:
            env.step(0)
        for i in np.flatnonzero(dones):
            _, info = singles[i].reset()  # the single env's next episode
            got = venv.reset_infos[i]
            assert got["activity"] == info["activity"] and got["steps"] == 0 and got["end_reason"] == ""
            for key in ("distance", "A", "disengagement"):
                assert np.isclose(got[key], info[key], rtol=0, atol=1e-9), key
            refreshed += 1
    assert refreshed >= 3


def test_reset_info_of_fresh_rows_is_the_resets_own():
    for env in (ApproachVectorEnv(5), LastStepVectorEnv(5)):
        _, info = env.reset(seed=3)
        again = env.reset_info(np.arange(5))
        assert set(again) == {k for k in info if not k.startswith("_")}
        for key, value in again.items():
            assert np.array_equal(value, info[key]), (type(env).__name__, key)


def test_sb3_adapter_steps_a_wrapped_or_foreign_same_step_env():
    # reset_info is the project's own: over a SyncVectorEnv, or behind Gymnasium's vector
    # wrappers, the adapter crashed at the first episode end
    pytest.importorskip("stable_baselines3")
    from approach_rl.sim.sb3 import SB3VecEnv

    envs = [gym.wrappers.vector.RecordEpisodeStatistics(ApproachVectorEnv(2)),
            SyncVectorEnv([ApproachEnv, ApproachEnv], autoreset_mode=AutoresetMode.SAME_STEP)]
    for venv in envs:
        env = SB3VecEnv(venv)
        env.reset()
        ended = 0
        for _ in range(40):
            env.step_async(np.zeros(2, dtype=np.int64))
            ended += int(env.step_wait()[2].sum())
        assert ended > 0, type(venv).__name__
