"""The fused (numba) backend of :class:`approach_rl.sim.vector.ApproachVectorEnv`'s ``step``.

The numpy kernel in :mod:`approach_rl.sim.core` spends about 100 numpy calls on a step, and at
N = 4096 numpy's per-call cost, not arithmetic, dominates. Here a step is one compiled pass
over the rows (move, bearing, observation, r1, end checks, the final-state copies and the
auto-reset of the rows that ended) doing exactly the numpy kernel's arithmetic in the same
order, so the results are bit-identical (tested on thousands of steps against the numpy path):

* ``+ - * /`` and ``sqrt`` are correctly rounded in both; numba compiles without
  ``fastmath``, so LLVM neither reorders nor contracts ``a * b + c`` into an FMA;
* the bearing and the start state's sin/cos are :mod:`approach_rl.sim.trig` in both (from
  those operations), not ``arctan2``/``sin``/``cos``: numpy's are SVML's on AVX-512
  machines and differ from the C library's, which numba would call, by an ulp on a few
  percent of inputs.

``BACKEND`` chooses: ``"auto"`` (numba when it imports, else numpy), ``"numba"`` or
``"numpy"``; the environment variable ``APPROACH_RL_SIM_BACKEND`` overrides it, and
``ApproachVectorEnv(backend=...)`` overrides both. numba is optional: without it everything
runs on the numpy path. The kernel compiles with ``cache=True`` (first compile a few seconds,
stored under ``__pycache__``; a later process loads it in well under a second), lazily at
the first ``ApproachVectorEnv`` that uses it, so processes that never build one never
import numba.
"""

from __future__ import annotations

import os
from dataclasses import fields

import numpy as np
from approach_rl.sim.last_step import FinalStates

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


def _ended(code: np.ndarray, fin_f: np.ndarray, fin_u: np.ndarray, m: int):
    """The ended rows and their final states, from the kernel's compact ``fin_f``/``fin_u``
    (computed only when someone reads ``info["final_state"]``)."""
    parts = {"x": fin_f[0, :m], "y": fin_f[1, :m], "fx": fin_f[2, :m], "fy": fin_f[3, :m],
             "activity": fin_u[2, :m].view(np.int64), "key": fin_u[0, :m], "t": fin_u[1, :m]}
    return np.flatnonzero(code), parts


def _own_memory(b) -> None:
    """Give every field of batch ``b`` its own contiguous memory: the kernel is compiled
    with ``noalias`` (``fused_kernels.NoAliasCompiler``), so two fields sharing memory would
    be undefined behaviour rather than merely slow."""
    seen: list[np.ndarray] = []
    for f in fields(b):
        a = getattr(b, f.name)
        if not a.flags.c_contiguous or any(np.may_share_memory(a, o) for o in seen):
            a = a.copy()
            setattr(b, f.name, a)
        seen.append(a)


class FusedStepper:
    """ApproachVectorEnv's step on the compiled kernel, for one :class:`core.World`."""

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
        # the small per-action / per-activity tables, rows in fused_kernels' MOVE ... DIS_SPAN order
        self.tab = np.zeros((8, 12))
        for r, v in enumerate((world.move, world.rot_c, world.rot_s, world.threshold, world.stop_lo,
                               world.stop_hi, world.dis_lo, world.dis_span)):
            self.tab[r, : len(v)] = v
        self.pools = (
            np.ascontiguousarray(pools.start.reshape(-1).astype(np.uint64)),
            np.ascontiguousarray(pools.count.reshape(-1).astype(np.uint64)),
            np.ascontiguousarray(pools.max_proba, dtype=np.float64),
            np.ascontiguousarray(pools.proba, dtype=np.float32),
        )
        self._batch = None
        self._rf = self._ru = None

    def step(self, b, actions: np.ndarray, base: np.ndarray, episode: np.ndarray, fixed: np.ndarray | None):
        """(obs, reward, terminated, truncated, info) of ApproachVectorEnv.step; ``b`` and
        ``episode`` in place. None when an action is out of range (nothing changed)."""
        if b is not self._batch:  # a reset: new rows, new arrays
            _own_memory(b)
            self._batch = b
            self._rf, self._ru = self.k.row_tables(b.activity, self.tab, *self.pools[:2])
            self._args = (b.key, b.t, b.activity, b.activity2, b.threshold, b.stop_lo, b.stop_hi, b.x, b.y,
                          b.fx, b.fy, b.d, b.alpha, self._rf, self._ru, self.p, self.max_steps, self.tab, *self.pools)
        has_fixed = fixed is not None
        ok, obs, final_obs, f, i, flags, fin_f, fin_u, ndone = self.k.step(
            actions, fixed if has_fixed else actions, has_fixed, base, episode, *self._args)
        if not ok:
            return None
        info = {"end_code": i[0], "activity": i[1], "distance": f[3], "A": f[1], "disengagement": f[2],
                "steps": i[2]}
        if ndone:
            info["final_obs"] = final_obs
            info["final_state"] = FinalStates(final_obs, lambda: _ended(i[0], fin_f, fin_u, ndone))
        return obs, f[0], flags[0], flags[1], info
