from __future__ import annotations

import warnings

import approach_rl  # noqa: F401  (registers the envs)
import gymnasium as gym
import numpy as np
import pytest
from approach_rl import ACTIVITIES
from approach_rl.sim import END_REASONS
from approach_rl.sim.approach_env import ApproachEnv
from approach_rl.sim.config import SimConfig
from approach_rl.sim.last_step_env import LastStepEnv
from approach_rl.sim.navigator import scripted_actions
from approach_rl.sim.render import plot_episode
from approach_rl.sim.vector import ApproachVectorEnv, LastStepVectorEnv
from gymnasium.utils.env_checker import check_env

IDS = ["approach_rl/Approach-v0", "approach_rl/LastStep-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", IDS)
def test_stable_baselines3_check_env(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(gym.make(env_id).unwrapped)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id, cls", [(IDS[0], ApproachVectorEnv), (IDS[1], LastStepVectorEnv)])
def test_make_vec_returns_the_twin(env_id, cls):
    vec = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(vec, cls)
    obs, info = vec.reset(seed=0)
    assert obs.shape == (3, 12) and obs.dtype == np.float32
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP


def test_constructs_with_no_arguments_and_obs_in_space():
    for env in (ApproachEnv(), LastStepEnv()):
        obs, _ = env.reset(seed=1)
        assert env.observation_space.contains(obs)


def test_seeded_reset_is_deterministic():
    env = ApproachEnv()
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    v = ApproachVectorEnv(4)
    assert np.array_equal(v.reset(seed=3)[0], v.reset(seed=3)[0])


def test_reset_options_fix_the_activity():
    env = ApproachEnv()
    for k in range(6):
        _, info = env.reset(seed=k, options={"activity": k})
        assert info["activity"] == k
    v = ApproachVectorEnv(8)
    obs, info = v.reset(seed=0, options={"activity": 4})
    assert (info["activity"] == 4).all()
    for _ in range(30):  # auto-resets keep the activity of the reset's options
        obs, *_, info = v.step(scripted_actions(obs))
        assert (info["activity"] == 4).all()


def test_start_never_inside_the_stopping_range():
    v = ApproachVectorEnv(2000)
    _, info = v.reset(seed=0)
    hi = v.world.stop_hi[info["activity"]]
    assert (info["distance"] > hi).all()


def _run(env: ApproachEnv, policy, seed: int, options=None) -> tuple[str, list[float]]:
    obs, _ = env.reset(seed=seed, options=options)
    rewards = []
    for _ in range(200):
        obs, r, term, trunc, info = env.step(policy(obs))
        rewards.append(r)
        if term or trunc:
            return info["end_reason"], rewards
    raise AssertionError("episode did not end")


def test_success_too_far_and_timeout_are_reached():
    env = ApproachEnv()
    reason, rewards = _run(env, lambda o: int(scripted_actions(o[None])[0]), seed=0)
    assert reason == "success" and rewards[-1] == 10.0
    turns = iter([1] * 6)  # face away from the user, then walk
    reason, rewards = _run(env, lambda o: next(turns, 0), seed=0)
    assert reason == "too_far" and rewards[-1] == -10.0
    reason, rewards = _run(env, lambda o: 1, seed=0)  # spin in place
    assert reason == "timeout" and len(rewards) == env.world.cfg.max_steps
    assert rewards[:-1] == [0.0] * (len(rewards) - 1) and rewards[-1] == -10.0


def test_out_of_view_and_behind_are_reached():
    found = set()
    narrow = ApproachEnv(config=SimConfig(fov_deg=5.0))
    loose = ApproachEnv(config=SimConfig(start_facing_spread_deg=180.0))
    nav = lambda o: int(scripted_actions(o[None])[0])  # noqa: E731
    for seed in range(40):
        found.add(_run(narrow, nav, seed)[0])
        found.add(_run(loose, nav, seed)[0])
    assert {"out_of_view", "behind"} <= found


def test_terminated_versus_truncated():
    env = ApproachEnv(config=SimConfig(max_steps=3))
    env.reset(seed=0)
    out = [env.step(1) for _ in range(3)]
    assert out[-1][2] is False and out[-1][3] is True and out[-1][4]["end_reason"] == "timeout"
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(1)


def test_last_step_too_close():
    cfg = SimConfig(last_steps_m=(0.0, 0.3, 0.6, 1.5))
    env = LastStepEnv(config=cfg)
    env.reset(seed=0, options={"activity": 4})  # Iron, 1.8-3.0 m: 1.5 m lands below 1.8
    _, r, term, trunc, info = env.step(3)
    assert info["end_reason"] == "too_close" and r == cfg.p2_failure_reward and term and not trunc


def test_every_end_reason_named():
    assert END_REASONS == ("", "success", "too_far", "too_close", "out_of_view", "behind", "timeout")


def test_invalid_action_is_a_clear_error():
    env = ApproachEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="expected 0 \\(FWD\\)"):
        env.step(5)


def test_rendering():
    env = ApproachEnv(render_mode="rgb_array")
    obs, _ = env.reset(seed=2)
    for _ in range(3):
        obs, *_ = env.step(int(scripted_actions(obs[None])[0]))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    episode = env.episode()
    fig = plot_episode(**episode)
    assert fig.axes[0].get_title().startswith(ACTIVITIES[episode["activity"]])
    last = LastStepEnv(render_mode="rgb_array")
    last.reset(seed=0)
    last.step(1)
    assert last.render().shape[2] == 3


def test_config_errors_name_the_key(tmp_path):
    from approach_rl.errors import ConfigError
    from approach_rl.settings import load

    toml = tmp_path / "c.toml"
    toml.write_text("[sim]\nturn_deg = 200\n")
    with pytest.raises(ConfigError, match=r"\[sim\]: turn_deg must be in \(0, 180\), got 200"):
        load(toml)
    toml.write_text("[sim]\nfov = 50\n")
    with pytest.raises(ConfigError, match="unknown key"):
        load(toml)
    with pytest.raises(ConfigError, match="too_far_m must exceed the farthest start"):
        ApproachEnv(config=SimConfig(too_far_m=5.0))
