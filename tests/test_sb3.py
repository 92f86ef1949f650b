"""Stable-Baselines3 through approach_rl.sim.sb3: the VecEnv API, and PPO learning P1's task."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from approach_rl.sim.config import SimConfig  # noqa: E402
from approach_rl.sim.sb3 import SB3VecEnv, make_vec_env  # noqa: E402
from approach_rl.sim.vector import ApproachVectorEnv  # noqa: E402

PPO_RECIPE = {"n_steps": 128, "batch_size": 1024, "n_epochs": 4, "learning_rate": 2e-3,
              "policy_kwargs": {"net_arch": [32, 32]}}
"""The README's recipe: 32 rows x 128 steps a rollout, 4 epochs of 4 minibatches, a small net."""


def test_vec_env_api_terminal_observation_and_time_limit():
    env = make_vec_env(n_envs=4, seed=3, monitor=False, config=SimConfig(max_steps=6), max_episode_steps=6)
    assert isinstance(env, SB3VecEnv) and env.num_envs == 4
    obs = env.reset()
    twin = ApproachVectorEnv(4, config=SimConfig(max_steps=6))
    np.testing.assert_array_equal(obs, twin.reset(seed=3)[0])  # row i seeded with 3 + i
    spin = np.ones(4, dtype=np.int64)  # turning in place never ends an episode before the limit
    for _ in range(5):
        obs, rew, dones, infos = env.step(spin)
        assert not dones.any() and not any(i["TimeLimit.truncated"] for i in infos)
    last = obs
    obs, rew, dones, infos = env.step(spin)
    assert dones.all() and rew.dtype == np.float32 and (rew == -10).all()
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] and info["end_reason"] == "timeout" and not info["is_success"]
        # the spin turned the user 30 deg in the robot's frame: the terminal obs is not the new start
        assert info["terminal_observation"].shape == (12,)
        assert not np.array_equal(info["terminal_observation"], obs[i])
        assert info["terminal_observation"][0] == pytest.approx(last[i, 0], abs=1e-6)
    assert env.get_attr("num_envs", [0, 1]) == [4, 4] and env.env_is_wrapped(object) == [False] * 4
    assert env.env_method("reset", seed=3)[0][0].shape == (4, 12)


def test_approach_rl_imports_without_stable_baselines3():
    code = ("import sys; sys.modules['stable_baselines3'] = None\n"
            "import approach_rl, approach_rl.sim.vector, approach_rl.policy\n"
            "try:\n    import approach_rl.sim.sb3\nexcept ImportError as e:\n    print('refused:', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "refused: approach_rl.sim.sb3 needs stable-baselines3" in out.stdout


def greedy_success(model, n: int = 2000, seed: int = 10_000) -> float:
    """Share of ``n`` fresh episodes (seeds the training never used) that end in success."""
    env = ApproachVectorEnv(n)
    obs, _ = env.reset(seed=seed)
    code = np.zeros(n, np.int64)
    for _ in range(env.world.cfg.max_steps):
        act, _ = model.predict(obs, deterministic=True)
        obs, _, _, _, info = env.step(act)
        first = (code == 0) & (info["end_code"] != 0)
        code[first] = info["end_code"][first]
    assert (code != 0).all()  # every episode ended within the step limit
    return float((code == 1).mean())


@pytest.mark.slow
def test_ppo_learns_the_approach_in_100k_steps(tmp_path, monkeypatch):
    from stable_baselines3 import PPO

    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path))  # SB3 makes an empty log folder even at verbose 0

    t0 = time.perf_counter()
    env = make_vec_env(n_envs=32, seed=0)
    model = PPO("MlpPolicy", env, seed=0, device="cpu", verbose=0, **PPO_RECIPE)
    model.learn(100_000)
    success = greedy_success(model)
    print(f"PPO 100k steps: greedy success {success:.1%} on 2,000 episodes, {time.perf_counter() - t0:.1f} s")
    assert success >= 0.98


def test_the_monitored_env_shows_the_reset_infos():
    # VecMonitor kept an empty list of its own: reset_infos read [{}, {}] through it
    env = make_vec_env(n_envs=2, seed=0)
    env.reset()
    assert env.reset_infos[0]["activity_name"] and env.reset_infos is env.venv.reset_infos
    for _ in range(60):  # every row ends (at the step limit at the latest) and auto-resets
        env.step(np.zeros(2, dtype=np.int64))
    assert env.reset_infos[1]["steps"] == 0 and "activity" in env.reset_infos[1]
