"""A tiny stand-in for the simulation's vector env, so the trainer is tested on its own.

Move-and-rotate: the robot starts at the origin facing +x, the user 2-5 m away within 60 deg;
FWD walks 0.4 m, L/R turn 30 deg. Stopping within 1.2-2.4 m ends in success. Same-step
autoreset and info arrays like approach_rl.sim.vector.
"""

from __future__ import annotations

import numpy as np
from approach_rl import seeding


class ToyVectorEnv:
    n_actions = 3

    def __init__(self, num_envs: int, *, max_steps: int = 30, last_step: bool = False) -> None:
        self.num_envs = num_envs
        self.max_steps = max_steps
        self.last_step = last_step
        self._rng = seeding.rng(0, "toy")

    def _new(self, rows: np.ndarray) -> None:
        n = int(rows.sum())
        self.x[rows] = 0.0
        self.y[rows] = 0.0
        self.h[rows] = 0.0
        r = self._rng.uniform(2.0, 5.0, n) if not self.last_step else self._rng.uniform(1.2, 2.4, n)
        a = self._rng.uniform(-np.pi / 3, np.pi / 3, n) if not self.last_step else np.zeros(n)
        self.ux[rows] = r * np.cos(a)
        self.uy[rows] = r * np.sin(a)
        self.t[rows] = 0
        self.act[rows] = self._rng.integers(0, 6, n)

    def _obs(self) -> np.ndarray:
        dx, dy = self.ux - self.x, self.uy - self.y
        d = np.hypot(dx, dy)
        alpha = np.angle(np.exp(1j * (np.arctan2(dy, dx) - self.h)))
        probs = np.full((self.num_envs, 6), 0.02)
        probs[np.arange(self.num_envs), self.act] = 0.9
        sh = np.stack([dx, dy + 0.2, dx, dy - 0.2], axis=1)
        return np.concatenate([d[:, None], alpha[:, None], sh, probs], axis=1).astype(np.float32)

    def reset(self, *, seed: int | None = None, options=None):
        self._rng = seeding.rng(0 if seed is None else seed, "toy")
        n = self.num_envs
        self.x, self.y, self.h = np.zeros(n), np.zeros(n), np.zeros(n)
        self.ux, self.uy = np.zeros(n), np.zeros(n)
        self.t = np.zeros(n, dtype=np.int64)
        self.act = np.zeros(n, dtype=np.int64)
        self._new(np.ones(n, dtype=bool))
        return self._obs(), {"activity": self.act.copy()}

    def step(self, actions: np.ndarray):
        actions = np.asarray(actions)
        d0 = np.hypot(self.ux - self.x, self.uy - self.y)
        if self.last_step:
            step = np.array([0.0, 0.3, 0.6, 0.9])[actions]
            d = d0 - step
            success = d >= 0.9
            reward = np.where(success, -(1.0 - step / 1.0) * 0.5, -1.0)
            end = np.where(success, 1, 3)
            info = {"end_code": end, "activity": self.act.copy(), "distance": d}
            self._new(np.ones(self.num_envs, dtype=bool))
            term = np.ones(self.num_envs, dtype=bool)
            return self._obs(), reward, term, np.zeros_like(term), info
        fwd = actions == 0
        self.h += np.where(actions == 1, np.pi / 6, np.where(actions == 2, -np.pi / 6, 0.0))
        self.x += np.where(fwd, 0.4 * np.cos(self.h), 0.0)
        self.y += np.where(fwd, 0.4 * np.sin(self.h), 0.0)
        self.t += 1
        obs = self._obs()
        d, alpha = obs[:, 0].astype(np.float64), obs[:, 1].astype(np.float64)
        inside = d <= 2.4
        code = np.zeros(self.num_envs, dtype=np.int64)
        code[inside & (d >= 1.2)] = 1
        code[inside & (d < 1.2)] = 3
        code[(code == 0) & (np.abs(alpha) > np.pi / 2)] = 4
        code[(code == 0) & (d > 6.0)] = 2
        trunc = (code == 0) & (self.t >= self.max_steps)
        code[trunc] = 6
        term = (code > 0) & ~trunc
        done = term | trunc
        reward = np.where(d > d0, -0.5, 0.0)
        reward = np.where(done, np.where(code == 1, 10.0, -10.0), reward)
        info = {"end_code": code, "activity": self.act.copy(), "distance": d}
        if done.any():
            self._new(done)
            obs = self._obs()
        return obs, reward, term, trunc, info


def test_toy_env_autoresets_same_step():
    env = ToyVectorEnv(8)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (8, 12)
    for _ in range(40):
        obs, r, term, trunc, info = env.step(np.zeros(8, dtype=np.int64))
    assert obs.dtype == np.float32 and info["end_code"].shape == (8,)


def test_toy_env_is_a_function_of_its_reset_seed():
    a, b = ToyVectorEnv(4), ToyVectorEnv(4)
    assert np.array_equal(a.reset(seed=5)[0], b.reset(seed=5)[0])
    assert not np.array_equal(a.reset(seed=6)[0], b.reset(seed=5)[0])
