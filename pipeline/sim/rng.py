"""Counter-based randomness: every draw is a hash of (episode key, counter).

The single environment and the vector twin compute the same hash for the same episode and
step, so they agree exactly without sharing a generator, and a batch draw is a handful of
vectorised integer operations with no per-env state to advance.
"""

from __future__ import annotations

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_COUNTER = np.uint64(0xD1B54A32D192ED03)
_S30, _S27, _S31, _S32 = (np.uint64(s) for s in (30, 27, 31, 32))
_LOW32 = np.uint64(0xFFFFFFFF)
_INV32 = 1.0 / 4294967296.0

RESET_COUNTER = 1 << 40
"""Counters at and above this are start-state draws; below, step t uses counter t."""
NAV_COUNTER = 1 << 41
"""LastStep: navigation attempt a of an episode has key mix(episode key, NAV_COUNTER + a)."""


def splitmix64(x: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser of a uint64 array (wrapping arithmetic)."""
    z = x + _GOLDEN
    tmp = z >> _S30
    z ^= tmp
    z *= _M1
    np.right_shift(z, _S27, out=tmp)
    z ^= tmp
    z *= _M2
    np.right_shift(z, _S31, out=tmp)
    z ^= tmp
    return z


def mix(key: np.ndarray, counter: np.ndarray | int) -> np.ndarray:
    """A 64-bit hash of (key, counter), both uint64 (arrays broadcast)."""
    return splitmix64(key + np.asarray(counter, dtype=np.uint64) * _COUNTER)


def below(h: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Integers uniform in [0, count) from the high 32 bits of ``h`` (multiply-shift); count
    is uint64 below 2**32."""
    r = h >> _S32
    r *= count
    r >>= _S32
    return r


def low_uniform(h: np.ndarray) -> np.ndarray:
    """A uniform in [0, 1) from the low 32 bits of ``h`` (independent of :func:`below`)."""
    return (h & _LOW32).astype(np.float64) * _INV32


def uniforms16(h: np.ndarray) -> np.ndarray:
    """Four uniforms in [0, 1) of 16-bit resolution from one hash: rows of a (4, n) array
    (enough for a start state; one hash instead of two)."""
    return (h.view(np.uint16).reshape(-1, 4).T.astype(np.float64) + 0.5) * (1.0 / 65536.0)


def seed_key(seeds: int | list[int] | np.ndarray) -> np.ndarray:
    """Base keys (uint64 array) of envs seeded with ``seeds`` (any ints, taken modulo 2**64)."""
    flat = np.ravel(np.asarray(seeds, dtype=object))
    arr = np.array([int(s) % (1 << 64) for s in flat], dtype=np.uint64)
    return splitmix64(arr ^ np.uint64(0x5EED5EED5EED5EED))


def episode_keys(base: np.ndarray, episode: np.ndarray) -> np.ndarray:
    """The key of episode number ``episode`` of envs with base keys ``base``."""
    return mix(base, episode)


class EpisodeStream:
    """A single env's episode keys: ``reset(seed=s)`` restarts at episode 0 of seed s (what
    env i of a vector env reset with s - i plays), a plain ``reset()`` plays the next episode."""

    def __init__(self) -> None:
        self.base: np.ndarray | None = None
        self.episode = 0

    def next(self, seed: int | None, np_random: np.random.Generator) -> np.ndarray:
        if seed is not None or self.base is None:
            s = seed if seed is not None else int(np_random.integers(0, 2**63))
            self.base, self.episode = seed_key(s), 0
        else:
            self.episode += 1
        return episode_keys(self.base, np.array([self.episode], dtype=np.uint64))
