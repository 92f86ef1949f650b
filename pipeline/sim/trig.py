"""atan2, sin and cos from +, -, *, / and floor only, so every backend gets the same bits.

numpy's ``arctan2`` is SVML's on AVX-512 machines and the C library's elsewhere, and numba
calls the C library's ``atan2``, ``sin`` and ``cos``: they differ by an ulp on a few percent
of inputs, which would make the numpy twin and the fused (numba) step disagree, or agree on
one machine only. These are Cephes' ``atan`` (rational approximation of degree 4/5 after
range reduction) with the quadrant logic of ``atan2``, and Cephes' ``sin``/``cos``
polynomials after a three-part (Cody-Waite) reduction by pi/2, each written twice with the
same operations in the same order:

* :func:`bearing1` and :func:`sincos1`, on Python floats, which numba also compiles
  (``fused_kernels``);
* :func:`bearing` and :func:`sincos`, on numpy arrays (conditionals become ``np.where``;
  each arithmetic step is one correctly rounded ufunc, as each Python float operation is).

Python floats, numpy's ufuncs and numba without ``fastmath`` all round every +, -, *, / once
(no FMA contraction) and floor exactly, so the forms agree bit for bit;
``tests/test_sim_trig.py`` checks it. Accuracy: within 2 ulp of numpy's ``arctan2``,
``sin`` and ``cos`` (for |angle| up to 1e4; next to the zeros of sin and cos the error is
absolute, below 1e-30). Signed zeros count as +0 in the bearing
(atan2(-0.0, -1) is pi here, -pi in numpy; atan2(0, -0.0) is 0): it lies in [-pi, pi].
"""

from __future__ import annotations

import math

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
S0, S1, S2, S3, S4, S5 = (
    1.58962301576546568060e-10,
    -2.50507477628578072866e-8,
    2.75573136213857245213e-6,
    -1.98412698295895385996e-4,
    8.33333333332211858878e-3,
    -1.66666666666666307295e-1,
)
C0, C1, C2, C3, C4, C5 = (
    -1.13585365213876817300e-11,
    2.08757008419747316778e-9,
    -2.75573141792967388112e-7,
    2.48015872888517045348e-5,
    -1.38888888888730564116e-3,
    4.16666666666665929218e-2,
)
TWO_OVER_PI = 0.63661977236758134308
PIO2_1, PIO2_2, PIO2_3 = 1.57079625129699707031, 7.54978941586159635335e-8, 5.39030285815811905290e-15
"""pi/2 in three parts (twice Cephes' DP1-DP3): k * PIO2_1 is exact for the small k here."""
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


def sincos1(a: float) -> tuple[float, float]:
    """(sin a, cos a) for one angle (radians). Conditionals pick between computed values
    only, like :func:`bearing1`."""
    k = float(math.floor(a * TWO_OVER_PI + 0.5))
    r = ((a - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    s = r + r * z * (((((S0 * z + S1) * z + S2) * z + S3) * z + S4) * z + S5)
    c = (1.0 - 0.5 * z) + z * z * (((((C0 * z + C1) * z + C2) * z + C3) * z + C4) * z + C5)
    q = k - 4.0 * float(math.floor(k * 0.25))  # the quadrant, 0..3
    ns = 0.0 - s
    nc = 0.0 - c
    sin_a = s if q == 0.0 else (c if q == 1.0 else (ns if q == 2.0 else nc))
    cos_a = c if q == 0.0 else (ns if q == 1.0 else (nc if q == 2.0 else s))
    return sin_a, cos_a


def sincos(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sin a, cos a) element-wise, bit-identical to :func:`sincos1`."""
    a = np.asarray(a, dtype=np.float64)
    if a.size <= SMALL_N:
        pairs = [sincos1(v) for v in a.ravel().tolist()]
        out = np.array(pairs, dtype=np.float64).reshape(-1, 2)
        return out[:, 0].reshape(a.shape), out[:, 1].reshape(a.shape)
    k = np.floor(a * TWO_OVER_PI + 0.5)
    r = ((a - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    s = r + r * z * (((((S0 * z + S1) * z + S2) * z + S3) * z + S4) * z + S5)
    c = (1.0 - 0.5 * z) + z * z * (((((C0 * z + C1) * z + C2) * z + C3) * z + C4) * z + C5)
    q = k - 4.0 * np.floor(k * 0.25)
    ns, nc = 0.0 - s, 0.0 - c
    sin_a = np.select([q == 0.0, q == 1.0, q == 2.0], [s, c, ns], nc)
    cos_a = np.select([q == 0.0, q == 1.0, q == 2.0], [c, ns, nc], s)
    return sin_a, cos_a
