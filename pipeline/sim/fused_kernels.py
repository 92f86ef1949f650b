"""Compiled kernels of the fused backend (imported only by :mod:`approach_rl.sim.fused`, and
only when numba is installed). Module-level functions so ``cache=True`` can store them."""

from __future__ import annotations

import numba as nb
import numpy as np

golden = np.uint64(0x9E3779B97F4A7C15)
m1 = np.uint64(0xBF58476D1CE4E5B9)
m2 = np.uint64(0x94D049BB133111EB)
counter_mul = np.uint64(0xD1B54A32D192ED03)
s16, s27, s30, s31, s32, s48 = (np.uint64(s) for s in (16, 27, 30, 31, 32, 48))
low16 = np.uint64(0xFFFF)
low32 = np.uint64(0xFFFFFFFF)
one = np.uint64(1)
zero = np.uint64(0)
reset_counter = np.uint64(1 << 40)
inv32 = 1.0 / 4294967296.0
inv16 = 1.0 / 65536.0
jit = nb.njit(cache=True, nogil=True, error_model="numpy")
inline = nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")

@inline
def mix(key, counter):
    z = key + counter * counter_mul + golden
    z ^= z >> s30
    z *= m1
    z ^= z >> s27
    z *= m2
    z ^= z >> s31
    return z

@jit
def move(actions, mv, rc, rs, x, y, fx, fy, t, d, d_prev):
    """P1 step of every row in place up to the bearing; False on an invalid action."""
    n = len(actions)
    for i in range(n):
        if actions[i] < 0 or actions[i] > 2:
            return False
    for i in range(n):
        k = actions[i]
        c = rc[k]
        s = rs[k]
        xi = x[i] - mv[k]
        yi = y[i]
        x[i] = c * xi + s * yi
        y[i] = c * yi - s * xi
        fxi = fx[i]
        fyi = fy[i]
        fx[i] = c * fxi + s * fyi
        fy[i] = c * fyi - s * fxi
        t[i] += one
        d_prev[i] = d[i]
        d[i] = np.sqrt(x[i] * x[i] + y[i] * y[i])
    return True

@inline
def observe_row(i, obs, a_out, dis_out, o, key, t, act, act2, thr, x, y, fx, fy, d, p, pstart, pcount, maxp, proba, dlo, dspan):
    """obs[i] (all but column 1, the bearing), A and disengagement of row i."""
    di = d[i]
    h = mix(key[i], t[i])
    wear = di > p[0]
    pool = act[i] + (6 if wear else 0)
    row = (((h >> s32) * pcount[pool]) >> s32) + pstart[pool]
    scale = p[1] if wear else 1.0 - di * p[2]
    a_out[o] = scale * maxp[row]
    for j in range(6):
        obs[i, 6 + j] = proba[row, j]
    hw = p[3]
    gx = fx[i] * hw
    gy = fy[i] * hw
    obs[i, 0] = di
    obs[i, 2] = x[i] + gy
    obs[i, 3] = y[i] - gx
    obs[i, 4] = x[i] - gy
    obs[i, 5] = y[i] + gx
    idx = act2[i] + (1 if di >= thr[i] else 0)
    dis_out[o] = dlo[idx] + np.float64(h & low32) * inv32 * dspan[idx]

@jit
def outcome(key, t, act, act2, thr, slo, shi, x, y, fx, fy, d, alpha, d_prev, p, max_steps,
            pstart, pcount, maxp, proba, dlo, dspan):
    """Observations, r1, end codes and the info columns of the step ``move`` began."""
    n = len(key)
    obs = np.empty((n, 12), np.float32)
    reward = np.empty(n)
    code = np.zeros(n, np.int64)
    a_out = np.empty(n)
    dis_out = np.empty(n)
    act_out = np.empty(n, np.int64)
    dist_out = np.empty(n)
    steps = np.empty(n, np.int64)
    term = np.zeros(n, np.bool_)
    trunc = np.zeros(n, np.bool_)
    literal = p[9] != 0.0
    too_far = p[4]
    half_fov = p[5]
    cos_behind = p[6]
    r_success = p[7]
    r_failure = p[8]
    ndone = 0
    for i in range(n):
        observe_row(i, obs, a_out, dis_out, i, key, t, act, act2, thr, x, y, fx, fy, d, p, pstart, pcount, maxp, proba, dlo, dspan)
        obs[i, 1] = alpha[i]
        di = d[i]
        delta = di - d_prev[i]
        penalty = a_out[i] - delta if literal else a_out[i] + delta
        reward[i] = -penalty if delta > 1e-9 else 0.0
        in_range = di >= slo[i] and di <= shi[i]
        c = 0
        if in_range:
            if abs(alpha[i]) > half_fov:
                c = 4  # OUT_OF_VIEW
            elif -(fx[i] * x[i] + fy[i] * y[i]) < cos_behind * di:
                c = 5  # BEHIND
            else:
                c = 1  # SUCCESS
        elif di > too_far:
            c = 2  # TOO_FAR
        elif t[i] >= max_steps:
            c = 6  # TIMEOUT
        if c != 0:
            ndone += 1
            code[i] = c
            reward[i] = r_success if c == 1 else r_failure
            if c == 6:
                trunc[i] = True
            else:
                term[i] = True
        act_out[i] = act[i]
        dist_out[i] = di
        steps[i] = np.int64(t[i])
    return obs, reward, code, a_out, dis_out, act_out, dist_out, steps, term, trunc, ndone

@jit
def restart(code, ndone, obs, base, episode, fixed, has_fixed, key, t, act, act2, thr, slo, shi,
            x, y, fx, fy, d, p, tab_thr, tab_slo, tab_shi, pstart, pcount, maxp, proba, dlo, dspan):
    """Copy the ended state, then start the next episode of every ended row in place (what
    ``core.start`` does, with the C library's cos/sin, as numpy's float64 cos/sin are).

    Returns the final state's copies, the restarted rows and their new (x, y) for the
    bearing (``arctan2`` in numpy, then :func:`put_alpha`)."""
    n = len(code)
    final_obs = obs.copy()
    cx = x.copy()
    cy = y.copy()
    cfx = fx.copy()
    cfy = fy.copy()
    cact = act.copy()
    ckey = key.copy()
    ct = t.copy()
    rows = np.empty(ndone, np.int64)
    rx = np.empty(ndone)
    ry = np.empty(ndone)
    a_tmp = np.empty(1)
    dis_tmp = np.empty(1)
    j = 0
    for i in range(n):
        if code[i] == 0:
            continue
        episode[i] += one
        k = mix(base[i], episode[i])
        h = mix(k, reset_counter)
        u_act = (np.float64(h & low16) + 0.5) * inv16
        u_gap = (np.float64((h >> s16) & low16) + 0.5) * inv16
        u_bear = (np.float64((h >> s32) & low16) + 0.5) * inv16
        u_face = (np.float64((h >> s48) & low16) + 0.5) * inv16
        if has_fixed:
            ak = fixed[i]
        else:
            ak = min(np.int64(u_act * 6), 5)
        d0 = tab_shi[ak] + p[10] + u_gap * p[11]
        bearing = (2.0 * u_bear - 1.0) * p[12]
        facing = bearing + np.pi + (2.0 * u_face - 1.0) * p[13]
        xi = d0 * np.cos(bearing)
        yi = d0 * np.sin(bearing)
        key[i] = k
        t[i] = zero
        act[i] = ak
        act2[i] = ak * 2
        thr[i] = tab_thr[ak]
        slo[i] = tab_slo[ak]
        shi[i] = tab_shi[ak]
        x[i] = xi
        y[i] = yi
        fx[i] = np.cos(facing)
        fy[i] = np.sin(facing)
        d[i] = np.sqrt(xi * xi + yi * yi)
        observe_row(i, obs, a_tmp, dis_tmp, 0, key, t, act, act2, thr, x, y, fx, fy, d, p, pstart, pcount, maxp, proba, dlo, dspan)
        rows[j] = i
        rx[j] = xi
        ry[j] = yi
        j += 1
    return final_obs, cx, cy, cfx, cfy, cact, ckey, ct, rows, rx, ry


@jit
def put_alpha(rows, al, alpha, obs):
    for j in range(len(rows)):
        alpha[rows[j]] = al[j]
        obs[rows[j], 1] = al[j]
