"""The bearing atan2(y, x) from +, -, *, / only, so every backend gets the same bits.

numpy's ``arctan2`` is SVML's on AVX-512 machines and the C library's elsewhere, and numba
calls the C library's ``atan2``: they differ by an ulp on a few percent of inputs, which would
make the numpy twin and the fused (numba) step disagree. This is Cephes' ``atan`` (rational
approximation of degree 4/5 after range reduction, about 1e-16 relative error) with the
quadrant logic of ``atan2``, written twice with the same operations in the same order:

* :func:`bearing1`, on Python floats, which numba also compiles (``fused_kernels``);
* :func:`bearing`, on numpy arrays (branches become ``np.where``; each arithmetic step is one
  correctly rounded ufunc, as each Python float operation is).

Python floats, numpy's ufuncs and numba without ``fastmath`` all round every +, -, *, / once
(no FMA contraction), so the three agree exactly; ``tests/test_sim_bearing.py`` checks it.
It is within 2 ulp of numpy's ``arctan2`` except on signed zeros, which count as +0
(atan2(-0.0, -1) is pi here, -pi in numpy; atan2(0, -0.0) is 0): the result lies in [-pi, pi].
"""

from __future__ import annotations

import numpy as np

P0, P1, P2, P3, P4 = (
    -8.750608600031904122785e-1,
    -1.615753718733365076637e1,
    -7.500855792314704667340e1,
    -1.228866684490136173410e2,
    -6.485021904942025371773e1,
)
Q0, Q1, Q2, Q3, Q4 = (
    2.485846490142306297962e1,
    1.650270098316988542046e2,
    4.328810604912902668951e2,
    4.853903996359136964868e2,
    1.945506571482613964425e2,
)
PIO4 = 0.78539816339744830962
PIO2 = 1.57079632679489661923
PI = 3.14159265358979323846
HALF_MOREBITS = 3.061616997868382943065e-17
"""Half of pi/2's rounding error, added back with pi/4 (Cephes' ``0.5 * MOREBITS``)."""
REDUCE_ABOVE = 0.66
"""Above this ratio min/max, atan uses pi/4 + atan((t - 1) / (t + 1)) (Cephes' switch)."""
SMALL_N = 16
"""Batches up to this size take the per-element Python path (numpy's per-call cost dominates)."""


def bearing1(y: float, x: float) -> float:
    """atan2(y, x) in [-pi, pi] for one point (0 at the origin).

    Branch-free on purpose: every operation runs and the conditionals only pick between
    computed values, so in a numba loop LLVM turns them into selects and vectorizes it
    (``0.0 - x`` rather than ``abs``, one division for the reduced argument)."""
    ax = x if x > 0.0 else 0.0 - x
    ay = y if y > 0.0 else 0.0 - y
    steep = ay > ax
    mx = ay if steep else ax
    mn = ax if steep else ay
    red = mn > REDUCE_ABOVE * mx
    # atan(mn / mx) = pi/4 + atan((mn - mx) / (mn + mx))
    num = mn - mx if red else mn
    den = mn + mx if red else mx
    den = 1.0 if den == 0.0 else den
    t = num / den
    z = t * t
    p = (((P0 * z + P1) * z + P2) * z + P3) * z + P4
    q = ((((z + Q0) * z + Q1) * z + Q2) * z + Q3) * z + Q4
    r = t * (z * p / q) + t
    rr = (r + HALF_MOREBITS) + PIO4
    r = rr if red else r
    rs = PIO2 - r
    r = rs if steep else r
    rx = PI - r
    r = rx if x < 0.0 else r
    ry = 0.0 - r
    return ry if y < 0.0 else r


def bearing(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """atan2(y, x) element-wise (float64 arrays of one shape), bit-identical to :func:`bearing1`."""
    y = np.asarray(y, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if y.size <= SMALL_N:
        return np.array([bearing1(a, b) for a, b in zip(y.ravel().tolist(), x.ravel().tolist(), strict=True)]).reshape(y.shape)
    ax, ay = np.abs(x), np.abs(y)
    steep = ay > ax
    mx = np.where(steep, ay, ax)
    mn = np.where(steep, ax, ay)
    red = mn > REDUCE_ABOVE * mx
    num = np.where(red, mn - mx, mn)
    den = np.where(red, mn + mx, mx)
    den[den == 0.0] = 1.0
    t = num / den
    z = t * t
    p = (((P0 * z + P1) * z + P2) * z + P3) * z + P4
    q = ((((z + Q0) * z + Q1) * z + Q2) * z + Q3) * z + Q4
    r = t * (z * p / q) + t
    r = np.where(red, (r + HALF_MOREBITS) + PIO4, r)
    r = np.where(steep, PIO2 - r, r)
    r = np.where(x < 0.0, PI - r, r)
    return np.where(y < 0.0, 0.0 - r, r)
