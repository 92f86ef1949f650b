"""Compiled kernel of the fused backend (imported only by :mod:`approach_rl.sim.fused`, and
only when numba is installed). Module-level functions so ``cache=True`` can store them."""

from __future__ import annotations

import numba as nb
import numpy as np
from approach_rl.sim.trig import bearing1, sincos1
from numba.core.compiler import Compiler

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


class NoAliasCompiler(Compiler):
    """numba's default pipeline with its ``noalias`` flag: argument arrays are declared not to
    overlap, so LLVM vectorizes loops over many arrays without run-time overlap checks (it
    gives up past a few). True of every kernel here: the state arrays are distinct (the only
    argument passed twice, ``actions`` as ``fixed``, is only read)."""

    def __init__(self, typingctx, targetctx, library, args, return_type, flags, locals):
        flags = flags.copy()
        flags.noalias = True
        super().__init__(typingctx, targetctx, library, args, return_type, flags, locals)


jit = nb.njit(cache=True, nogil=True, error_model="numpy", pipeline_class=NoAliasCompiler)
inline = nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
atan2 = inline(bearing1)
sin_cos = inline(sincos1)

# rows of the small float table ``tab`` (see fused.FusedStepper)
MOVE, ROT_C, ROT_S, THRESHOLD, STOP_LO, STOP_HI, DIS_LO, DIS_SPAN = range(8)
# rows of the per-row tables ``rf`` (float) and ``ru`` (uint64), see set_row_tables
DLO_NEAR, DSPAN_NEAR, DLO_FAR, DSPAN_FAR = range(4)
PSTART_CAM, PCOUNT_CAM, PSTART_WEAR, PCOUNT_WEAR = range(4)
# rows of the float output ``outf``
REWARD, A, DIS, DIST = range(4)
# rows of the int output ``outi``
CODE, ACT, STEPS = range(3)
# rows of the ended rows' final state, ``fin_f`` (float) and ``fin_u`` (uint64)
FIN_X, FIN_Y, FIN_FX, FIN_FY = range(4)
FIN_KEY, FIN_T, FIN_ACT = range(3)


@inline
def mix(key, counter):
    z = key + counter * counter_mul + golden
    z ^= z >> s30
    z *= m1
    z ^= z >> s27
    z *= m2
    z ^= z >> s31
    return z


@inline
def start_obs_row(i, obs, key, t, act, x, y, fx, fy, d, alpha, p, pstart, pcount, proba):
    """obs[i] of a row that has just restarted (its A and disengagement are not reported)."""
    di = d[i]
    h = mix(key[i], t[i])
    pool = act[i] + (6 if di > p[0] else 0)
    row = (((h >> s32) * pcount[pool]) >> s32) + pstart[pool]
    for j in range(6):
        obs[i, 6 + j] = proba[row, j]
    hw = p[3]
    gx = fx[i] * hw
    gy = fy[i] * hw
    obs[i, 0] = di
    obs[i, 1] = alpha[i]
    obs[i, 2] = x[i] + gy
    obs[i, 3] = y[i] - gx
    obs[i, 4] = x[i] - gy
    obs[i, 5] = y[i] + gx


@inline
def restart_row(i, fixed, has_fixed, base, episode, key, t, act, act2, thr, slo, shi, x, y, fx, fy, d, alpha, p, tab):
    """Row i's next episode (what ``core.start`` does)."""
    episode[i] += one
    k = mix(base[i], episode[i])
    h = mix(k, reset_counter)
    u_act = (np.float64(h & low16) + 0.5) * inv16
    u_gap = (np.float64((h >> s16) & low16) + 0.5) * inv16
    u_bear = (np.float64((h >> s32) & low16) + 0.5) * inv16
    u_face = (np.float64((h >> s48) & low16) + 0.5) * inv16
    ak = fixed[i] if has_fixed else min(np.int64(u_act * 6), 5)
    d0 = tab[STOP_HI, ak] + p[10] + u_gap * p[11]
    bearing = (2.0 * u_bear - 1.0) * p[12]
    facing = bearing + np.pi + (2.0 * u_face - 1.0) * p[13]
    sin_b, cos_b = sin_cos(bearing)
    sin_f, cos_f = sin_cos(facing)
    xi = d0 * cos_b
    yi = d0 * sin_b
    key[i] = k
    t[i] = zero
    act[i] = ak
    act2[i] = ak * 2
    thr[i] = tab[THRESHOLD, ak]
    slo[i] = tab[STOP_LO, ak]
    shi[i] = tab[STOP_HI, ak]
    x[i] = xi
    y[i] = yi
    fx[i] = cos_f
    fy[i] = sin_f
    d[i] = np.sqrt(xi * xi + yi * yi)
    alpha[i] = atan2(yi, xi)


@inline
def set_row_tables(i, k, rf, ru, tab, pstart, pcount):
    """Row i's copies of activity k's pool bounds and disengagement ranges: the draws loop
    reads them in order instead of gathering from the tables, so it vectorizes."""
    rf[DLO_NEAR, i] = tab[DIS_LO, 2 * k]
    rf[DSPAN_NEAR, i] = tab[DIS_SPAN, 2 * k]
    rf[DLO_FAR, i] = tab[DIS_LO, 2 * k + 1]
    rf[DSPAN_FAR, i] = tab[DIS_SPAN, 2 * k + 1]
    ru[PSTART_CAM, i] = np.uint32(pstart[k])
    ru[PCOUNT_CAM, i] = np.uint32(pcount[k])
    ru[PSTART_WEAR, i] = np.uint32(pstart[k + 6])
    ru[PCOUNT_WEAR, i] = np.uint32(pcount[k + 6])


@jit
def row_tables(act, tab, pstart, pcount):
    """The per-row tables of a freshly reset batch."""
    n = len(act)
    rf = np.empty((4, n))
    ru = np.empty((4, n), np.uint32)  # pool bounds fit 32 bits: half the bytes to stream
    for i in range(n):
        set_row_tables(i, act[i], rf, ru, tab, pstart, pcount)
    return rf, ru


@jit
def step(actions, fixed, has_fixed, base, episode, key, t, act, act2, thr, slo, shi, x, y, fx, fy, d, alpha,
         rf, ru, p, max_steps, tab, pstart, pcount, maxp, proba):
    """One P1 step of every row in place, auto-resetting ended rows.

    Returns (ok, obs, final_obs, outf, outi, outb, fin_f, fin_u, ndone): ok False (nothing
    changed) on an action outside 0..2; ``outf`` rows REWARD, A, DIS, DIST; ``outi`` rows
    CODE, ACT, STEPS; ``outb`` terminated and truncated; ``final_obs`` every row's observation
    before its reset; ``fin_f`` (x, y, fx, fy) and ``fin_u`` (key, t, activity) the final
    states of the ``ndone`` rows that ended, in row order, in their first ``ndone`` columns
    (``last_step.FinalStates`` spreads them out when someone reads them).

    Three passes over the rows rather than one, because LLVM vectorizes a loop only when its
    body has no branch it cannot turn into a select, and the bearing's two divisions and the
    hashes' 64-bit multiplies dominate unless vectorized:

    1. the move (branch-free: vectorized);
    2. bearing, draws, end codes and the geometric part of the observation (branch-free:
       each row's pool bounds and ranges come from ``rf``/``ru``, not table gathers);
    3. the pool gathers (A and the probabilities) and r1 (scalar);

    then the rare auto-resets. Measured at N = 4096 (bench/bench_env.py): one scalar loop
    ~130 us a step; these passes ~75 us; blocking them into L1-sized chunks was slower (LLVM
    re-checks each chunk loop's entry), and so was splitting pass 3 further."""
    n = len(actions)
    obs = np.empty((n, 12), np.float32)
    outf = np.empty((4, n))
    outi = np.empty((3, n), np.int64)
    outb = np.zeros((2, n), np.bool_)
    fin_f = np.empty((4, n))
    fin_u = np.empty((3, n), np.uint64)
    row = np.empty(n, np.uint64)  # unsigned: numba skips the negative-index wrap-around
    obs_w = obs.view(np.uint64)
    proba_w = proba.view(np.uint64)
    for i in range(n):
        if actions[i] < 0 or actions[i] > 2:
            return False, obs, obs, outf, outi, outb, fin_f, fin_u, 0
    mv0, mv1, mv2 = tab[MOVE, 0], tab[MOVE, 1], tab[MOVE, 2]
    rc0, rc1, rc2 = tab[ROT_C, 0], tab[ROT_C, 1], tab[ROT_C, 2]
    rs0, rs1, rs2 = tab[ROT_S, 0], tab[ROT_S, 1], tab[ROT_S, 2]
    reward = outf[REWARD]
    # pass 1: the move
    for i in range(n):
        k = actions[i]
        # selects, not table look-ups: the same values, and the loop vectorizes
        c = rc0 if k == 0 else (rc1 if k == 1 else rc2)
        s = rs0 if k == 0 else (rs1 if k == 1 else rs2)
        xi = x[i] - (mv0 if k == 0 else (mv1 if k == 1 else mv2))
        yi = y[i]
        fxi = fx[i]
        fyi = fy[i]
        # the robot turning by +theta turns the world by -theta in its frame
        xn = c * xi + s * yi
        yn = c * yi - s * xi
        fxn = c * fxi + s * fyi
        fyn = c * fyi - s * fxi
        x[i] = xn
        y[i] = yn
        fx[i] = fxn
        fy[i] = fyn
        ti = t[i] + one
        t[i] = ti
        outi[STEPS, i] = np.int64(ti)
        di = np.sqrt(xn * xn + yn * yn)
        reward[i] = di - d[i]  # the distance gained, turned into r1 below
        d[i] = di
        outf[DIST, i] = di
    literal = p[9] != 0.0
    # parameters as locals, and both sides of every conditional loaded first: a load inside
    # a conditional keeps it a branch (LLVM cannot speculate it), and these are unpredictable
    wear_above, wear_scale, inv_falloff, hw = p[0], p[1], p[2], p[3]
    too_far, half_fov, cos_behind, r_success, r_failure = p[4], p[5], p[6], p[7], p[8]
    scale = outf[A]
    code = outi[CODE]
    # pass 2: bearing, draws, end codes, the geometric observation
    for i in range(n):
        xi = x[i]
        yi = y[i]
        di = d[i]
        al = atan2(yi, xi)
        alpha[i] = al
        h = mix(key[i], t[i])
        wear = di > wear_above
        s_cam, c_cam, s_wear, c_wear = ru[PSTART_CAM, i], ru[PCOUNT_CAM, i], ru[PSTART_WEAR, i], ru[PCOUNT_WEAR, i]
        start = np.uint64(s_wear if wear else s_cam)
        count = np.uint64(c_wear if wear else c_cam)
        row[i] = (((h >> s32) * count) >> s32) + start
        scale[i] = wear_scale if wear else 1.0 - di * inv_falloff
        far = di >= thr[i]
        lo_n, sp_n, lo_f, sp_f = rf[DLO_NEAR, i], rf[DSPAN_NEAR, i], rf[DLO_FAR, i], rf[DSPAN_FAR, i]
        lo = lo_f if far else lo_n
        span = sp_f if far else sp_n
        outf[DIS, i] = lo + np.float64(h & low32) * inv32 * span
        # the end code as selects too: in range, out_of_view before behind
        in_range = (di >= slo[i]) & (di <= shi[i])
        abs_al = al if al > 0.0 else 0.0 - al
        behind = -(fx[i] * xi + fy[i] * yi) < cos_behind * di
        c_in = 4 if abs_al > half_fov else (5 if behind else 1)  # OUT_OF_VIEW, BEHIND, SUCCESS
        c_out = 2 if di > too_far else (6 if t[i] >= max_steps else 0)  # TOO_FAR, TIMEOUT
        code[i] = c_in if in_range else c_out
        gx = fx[i] * hw
        gy = fy[i] * hw
        obs[i, 0] = di
        obs[i, 1] = al
        obs[i, 2] = xi + gy
        obs[i, 3] = yi - gx
        obs[i, 4] = xi - gy
        obs[i, 5] = yi + gx
        outi[ACT, i] = act[i]
    # pass 3: the pool gathers and r1
    ndone = 0
    for i in range(n):
        r = row[i]
        a = scale[i] * maxp[r]
        scale[i] = a
        dl = reward[i]
        penalty = a - dl if literal else a + dl
        rw = -penalty if dl > 1e-9 else 0.0
        c = code[i]
        if c != 0:  # rare: a predictable branch
            rw = r_success if c == 1 else r_failure
            outb[1 if c == 6 else 0, i] = True
            row[ndone] = np.uint64(i)  # row i's pool row is no longer needed
            fin_f[FIN_X, ndone] = x[i]
            fin_f[FIN_Y, ndone] = y[i]
            fin_f[FIN_FX, ndone] = fx[i]
            fin_f[FIN_FY, ndone] = fy[i]
            fin_u[FIN_KEY, ndone] = key[i]
            fin_u[FIN_T, ndone] = t[i]
            fin_u[FIN_ACT, ndone] = np.uint64(act[i])
            ndone += 1
        reward[i] = rw
        # the six float32 probabilities as three 8-byte words: half the moves
        obs_w[i, 3] = proba_w[r, 0]
        obs_w[i, 4] = proba_w[r, 1]
        obs_w[i, 5] = proba_w[r, 2]
    final_obs = obs.copy() if ndone else obs
    # the auto-resets (about 4% of rows a step in the benchmark)
    for j in range(ndone):
        i = np.int64(row[j])
        restart_row(i, fixed, has_fixed, base, episode, key, t, act, act2, thr, slo, shi, x, y, fx, fy, d, alpha, p, tab)
        set_row_tables(i, act[i], rf, ru, tab, pstart, pcount)
        start_obs_row(i, obs, key, t, act, x, y, fx, fy, d, alpha, p, pstart, pcount, proba)
    return True, obs, final_obs, outf, outi, outb, fin_f, fin_u, ndone
