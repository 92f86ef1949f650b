"""trig: one atan2 and one sin/cos for every backend, bit-identical across them, close to numpy's."""

from __future__ import annotations

import numpy as np
import pytest
from approach_rl.sim import trig as B


def _points():
    g = np.random.default_rng(0)
    n = 20_000
    y = g.normal(size=n) * g.choice([1e-6, 1e-3, 1.0, 10.0, 1e3], n)
    x = g.normal(size=n) * g.choice([1e-6, 1e-3, 1.0, 10.0, 1e3], n)
    # the axes, the diagonals, the reduction switch and signed zeros
    edge = np.array([0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-300, -1e-300, B.REDUCE_ABOVE, 1 / B.REDUCE_ABOVE])
    ye, xe = np.meshgrid(edge, edge)
    return np.concatenate([y, ye.ravel()]), np.concatenate([x, xe.ravel()])


def test_vector_and_scalar_forms_give_the_same_bits():
    y, x = _points()
    vec = B.bearing(y, x)
    one = np.array([B.bearing1(a, b) for a, b in zip(y.tolist(), x.tolist(), strict=True)])
    assert np.array_equal(vec.view(np.uint64), one.view(np.uint64))
    # small batches take the per-element path: the same bits again
    assert np.array_equal(B.bearing(y[:5], x[:5]).view(np.uint64), vec[:5].view(np.uint64))


def test_numba_compiles_the_scalar_form_to_the_same_bits():
    nb = pytest.importorskip("numba")
    f = nb.njit(B.bearing1, error_model="numpy")
    y, x = _points()
    got = np.array([f(a, b) for a, b in zip(y, x, strict=True)])
    assert np.array_equal(got.view(np.uint64), B.bearing(y, x).view(np.uint64))


def test_within_two_ulp_of_numpy_arctan2_and_in_range():
    y, x = _points()
    got, ref = B.bearing(y, x), np.arctan2(y, x)
    assert np.all(np.abs(got) <= np.pi)
    signed_zero = (y == 0) | (x == 0)
    err = np.abs(got - ref)[~signed_zero]
    assert np.all(err <= 2 * np.spacing(np.abs(ref[~signed_zero])))
    # zeros count as +0: atan2(-0, -1) is pi (numpy: -pi); the origin is 0
    assert B.bearing1(-0.0, -1.0) == np.pi and B.bearing1(0.0, 0.0) == 0.0 and B.bearing1(-0.0, -0.0) == 0.0
    assert B.bearing1(0.0, -1.0) == np.pi and B.bearing1(1.0, 0.0) == np.pi / 2 and B.bearing1(-1.0, 0.0) == -np.pi / 2


def _angles():
    g = np.random.default_rng(1)
    # start bearings and facings lie within a few pi; the reduction is checked further out
    a = np.concatenate([g.uniform(-7.0, 7.0, 20_000), g.uniform(-1e4, 1e4, 2_000)])
    k = np.arange(-8, 9) * (np.pi / 4)  # quadrant edges
    return np.concatenate([a, k, np.nextafter(k, 10.0), np.nextafter(k, -10.0), [0.0, -0.0]])


def test_sincos_forms_give_the_same_bits():
    a = _angles()
    s, c = B.sincos(a)
    one = np.array([B.sincos1(v) for v in a.tolist()])
    assert np.array_equal(one[:, 0].view(np.uint64), s.view(np.uint64))
    assert np.array_equal(one[:, 1].view(np.uint64), c.view(np.uint64))
    s5, c5 = B.sincos(a[:5])  # the small-batch path
    assert np.array_equal(s5.view(np.uint64), s[:5].view(np.uint64)) and np.array_equal(c5, c[:5])


def test_numba_compiles_sincos_to_the_same_bits():
    nb = pytest.importorskip("numba")
    f = nb.njit(B.sincos1, error_model="numpy")
    a = _angles()
    got = np.array([f(v) for v in a])
    s, c = B.sincos(a)
    assert np.array_equal(got[:, 0].view(np.uint64), s.view(np.uint64))
    assert np.array_equal(got[:, 1].view(np.uint64), c.view(np.uint64))


def test_sincos_within_two_ulp_of_numpy():
    a = _angles()
    s, c = B.sincos(a)
    ref_s, ref_c = np.sin(a), np.cos(a)
    # next to the zeros (multiples of pi/2) the error is absolute, a few 1e-32
    assert np.all((np.abs(s - ref_s) <= 2 * np.spacing(np.abs(ref_s))) | (np.abs(s - ref_s) < 1e-30))
    assert np.all((np.abs(c - ref_c) <= 2 * np.spacing(np.abs(ref_c))) | (np.abs(c - ref_c) < 1e-30))
    assert B.sincos1(0.0) == (0.0, 1.0)
