"""The fused (numba) backend of :class:`approach_rl.sim.vector.ApproachVectorEnv`'s ``step``.

The numpy kernel in :mod:`approach_rl.sim.core` spends about 100 numpy calls on a step, and at
N = 4096 numpy's per-call cost, not arithmetic, dominates. Here one step is a few compiled
loops over the rows that do exactly the numpy kernel's arithmetic, in the same order, so the
results are bit-identical (tested on thousands of steps against the numpy path):

* ``+ - * /`` and ``sqrt`` are correctly rounded in both; numba compiles without
  ``fastmath``, so LLVM neither reorders nor contracts ``a * b + c`` into an FMA;
* the start state's ``cos``/``sin`` are the C library's in numba and gave the same bits as
  numpy's on this machine (checked by the backend test, which draws thousands of starts);
* ``arctan2`` is **not** computed in numba: on AVX-512 machines numpy's ``arctan2`` is SVML's
  and differs from the C library's ``atan2`` by an ulp on about 7% of inputs. The bearing is
  therefore one numpy ``arctan2`` call on the whole batch between two compiled loops (and one
  on the rows that restarted), so both backends share it.

``BACKEND`` chooses: ``"auto"`` (numba when it imports, else numpy), ``"numba"`` or
``"numpy"``; the environment variable ``APPROACH_RL_SIM_BACKEND`` overrides it, and
``ApproachVectorEnv(backend=...)`` overrides both. numba is optional: without it everything
runs on the numpy path. The kernels compile with ``cache=True`` (first compile a few seconds,
stored under ``__pycache__``; a later process loads them in well under a second), lazily at
the first ``ApproachVectorEnv`` that uses them, so processes that never build one never
import numba.
"""

from __future__ import annotations

import os

import numpy as np

BACKEND = "auto"
"""``"auto"`` | ``"numba"`` | ``"numpy"``: which ApproachVectorEnv.step runs (see module doc)."""

_kernels = None
_import_error: Exception | None = None


def resolve_backend(backend: str | None = None) -> str:
    """``"numba"`` or ``"numpy"`` for a requested backend (None: env var, then ``BACKEND``)."""
    choice = backend or os.environ.get("APPROACH_RL_SIM_BACKEND") or BACKEND
    if choice not in ("auto", "numba", "numpy"):
        raise ValueError(f"sim backend: expected 'auto', 'numba' or 'numpy', got {choice!r}")
    if choice == "numpy":
        return "numpy"
    if kernels() is None:
        if choice == "numba":
            raise ImportError(f"sim backend 'numba' requested but numba is unavailable: {_import_error}")
        return "numpy"
    return "numba"


def kernels():
    """The compiled kernels (a namespace), or None when numba is not installed."""
    global _kernels, _import_error
    if _kernels is None and _import_error is None:
        try:
            _kernels = _build()
        except ImportError as e:  # numba missing: the numpy path
            _import_error = e
    return _kernels


def _build():
    from approach_rl.sim import fused_kernels

    return fused_kernels


class FusedStepper:
    """ApproachVectorEnv's step on the compiled kernels, for one :class:`core.World`."""

    def __init__(self, world) -> None:
        self.k = kernels()
        cfg = world.cfg
        pools = world.pools
        gap_lo, gap_hi = cfg.start_gap_m
        self.p = np.array(
            [
                cfg.wearable_above_m,
                cfg.wearable_scale,
                1.0 / cfg.camera_falloff_m,
                0.5 * cfg.shoulder_width_m,
                cfg.too_far_m,
                world.half_fov,
                world.cos_behind,
                cfg.r1_success,
                cfg.r1_failure,
                0.0 if cfg.r1_distance_term == "magnitude" else 1.0,
                gap_lo,
                gap_hi - gap_lo,
                np.deg2rad(cfg.start_bearing_deg),
                np.deg2rad(cfg.start_facing_spread_deg),
            ],
            dtype=np.float64,
        )
        self.max_steps = np.uint64(cfg.max_steps)
        self.tabs = (
            np.ascontiguousarray(pools.start.reshape(-1).astype(np.uint64)),
            np.ascontiguousarray(pools.count.reshape(-1).astype(np.uint64)),
            np.ascontiguousarray(pools.max_proba, dtype=np.float64),
            np.ascontiguousarray(pools.proba, dtype=np.float32),
            np.ascontiguousarray(world.dis_lo, dtype=np.float64),
            np.ascontiguousarray(world.dis_span, dtype=np.float64),
        )
        self.start_tabs = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in (world.threshold, world.stop_lo, world.stop_hi))
        self.move_tabs = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in (world.move, world.rot_c, world.rot_s))
        self._d_prev = np.empty(0)

    def step(self, b, actions: np.ndarray, base: np.ndarray, episode: np.ndarray, fixed: np.ndarray | None):
        """(obs, reward, end code, A, disengagement, activity, distance, steps, terminated,
        truncated, final (obs, HandoverStates fields) or None); ``b`` and ``episode`` in place.
        None when an action is out of range (nothing changed)."""
        k = self.k
        if len(self._d_prev) != len(actions):
            self._d_prev = np.empty(len(actions))
        if not k.move(actions, *self.move_tabs, b.x, b.y, b.fx, b.fy, b.t, b.d, self._d_prev):
            return None
        np.arctan2(b.y, b.x, out=b.alpha)
        out = k.outcome(b.key, b.t, b.activity, b.activity2, b.threshold, b.stop_lo, b.stop_hi,
                        b.x, b.y, b.fx, b.fy, b.d, b.alpha, self._d_prev, self.p, self.max_steps, *self.tabs)
        obs, reward, code, a, dis, act, dist, steps, term, trunc, ndone = out
        final = None
        if ndone:
            has_fixed = fixed is not None
            final_obs, cx, cy, cfx, cfy, cact, ckey, ct, rows, rx, ry = k.restart(
                code, ndone, obs, base, episode, fixed if has_fixed else actions, has_fixed,
                b.key, b.t, b.activity, b.activity2, b.threshold, b.stop_lo, b.stop_hi, b.x, b.y, b.fx, b.fy, b.d,
                self.p, *self.start_tabs, *self.tabs)
            k.put_alpha(rows, np.arctan2(ry, rx), b.alpha, obs)
            final = (final_obs, cx, cy, cfx, cfy, cact, ckey, ct)
        return obs, reward, code, a, dis, act, dist, steps, term, trunc, final
