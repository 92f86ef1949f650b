"""The batch kernel both environments run: start states, observations and P1 steps.

The state is the user in the robot's own frame (the robot always sits at the origin facing
+x, Sect. 3.3.2): the shoulder centre (x, y) and the unit vector (fx, fy) the user faces. FWD
subtracts step_m from x; a turn rotates both vectors. Every function works on a
:class:`Batch` of any length, including 1: the single environment is this kernel at batch
size 1, which is why it and the vector twin agree (to rounding: numpy's ``arctan2``, ``sin``
and ``cos`` may take a SIMD loop for a long batch and a scalar one for a single row, which can
differ by an ulp; +, -, *, / and sqrt are correctly rounded in both).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from approach_rl import ACTIVITIES
from approach_rl.errors import ConfigError
from approach_rl.sim import predictions as _pred
from approach_rl.sim import rng
from approach_rl.sim import user_model as _um
from approach_rl.sim.config import SimConfig

END_REASONS: tuple[str, ...] = ("", "success", "too_far", "too_close", "out_of_view", "behind", "timeout")
"""``end_code`` indexes this tuple; 0 means the episode is still running."""
SUCCESS, TOO_FAR, TOO_CLOSE, OUT_OF_VIEW, BEHIND, TIMEOUT = range(1, 7)

OBS_DIM = 12
N_ACT = len(ACTIVITIES)
NO_CHANGE_M = 1e-9
"""r1 treats |d(t) - d(t-1)| below this as "did not increase": a turn rotates z and may move
its modulus by one rounding step."""


@dataclass(frozen=True)
class World:
    """A config, user model and prediction pools resolved into lookup tables."""

    cfg: SimConfig
    user_model: _um.UserModel
    pools: _pred.PredictionPools
    stop_lo: np.ndarray
    stop_hi: np.ndarray
    threshold: np.ndarray
    dis_lo: np.ndarray
    """(6 * 2,) disengagement range minimum, index activity * 2 + far."""
    dis_span: np.ndarray
    move: np.ndarray
    """Forward move of each P1 action (``SimConfig.actions``)."""
    rot_c: np.ndarray
    """cos of the angle each P1 action turns the robot."""
    rot_s: np.ndarray
    """sin of it (> 0 for a left turn)."""
    obs_rows: np.ndarray
    """(M, 12) float32: pool row i's probabilities in columns 6-11, zeros before."""
    last_steps: np.ndarray
    half_fov: float
    cos_behind: float

    @classmethod
    def build(
        cls,
        config: SimConfig | None = None,
        user_model: _um.UserModel | str | None = None,
        predictions: _pred.PredictionPools | str | None = None,
    ) -> World:
        """The world of ``config`` (default settings if None), ``user_model`` and
        ``predictions`` (a project folder's: :func:`approach_rl.sim.project.build_world`)."""
        cfg = config or SimConfig()
        um = _um.resolve(user_model, cfg.user_model)
        pools = _pred.resolve(predictions)
        stop = um.table("stopping_range_m")
        farthest, rule = ((cfg.room_radius_m, "room_radius_m") if cfg.start == "room" else
                          (stop[:, 1].max() + cfg.start_gap_m[1],
                           "largest stopping range edge + start_gap_m[1]"))
        if cfg.too_far_m <= farthest:
            raise ConfigError(f"[sim]: too_far_m must exceed the farthest start ({farthest:.2f} m "
                              f"= {rule}), got {cfg.too_far_m}")
        near, far = um.table("near"), um.table("far")
        lo = np.stack([near[:, 0], far[:, 0]], axis=1).ravel()
        hi = np.stack([near[:, 1], far[:, 1]], axis=1).ravel()
        move, turn = np.array(list(cfg.actions.values()), dtype=np.float64).reshape(-1, 2).T
        turn = np.deg2rad(turn)
        rows = np.zeros((len(pools.proba), OBS_DIM), dtype=np.float32)
        rows[:, 6:] = pools.proba
        return cls(
            cfg=cfg,
            user_model=um,
            pools=pools,
            stop_lo=stop[:, 0].copy(),
            stop_hi=stop[:, 1].copy(),
            threshold=um.table("threshold_m"),
            dis_lo=lo,
            dis_span=hi - lo,
            move=move,
            rot_c=np.cos(turn),
            rot_s=np.sin(turn),
            obs_rows=rows,
            last_steps=np.asarray(cfg.last_steps_m, dtype=np.float64),
            half_fov=float(np.deg2rad(cfg.fov_deg) / 2),
            cos_behind=float(np.cos(np.deg2rad(cfg.behind_limit_deg))),
        )

    # -- the user's reaction and the stopping rule, shared with the last step and the oracle --
    def a_scale(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whether the wearable is in use at distance ``d``, and the factor A(t) multiplies the
        drawn window's max probability by: Eq. 7 (camera, 1 - d/10) or Sect. 4.1 (wearable, 0.75)."""
        wear = d > self.cfg.wearable_above_m
        return wear, np.where(wear, self.cfg.wearable_scale, 1.0 - d * (1.0 / self.cfg.camera_falloff_m))

    def recognition(self, d: np.ndarray, activity: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pool rows drawn (from the high bits of hashes ``h``) at distance ``d``, and A(t)."""
        wear, scale = self.a_scale(d)
        rows = self.pools.draw(activity + wear * N_ACT, h)
        return rows, scale * np.take(self.pools.max_proba, rows)

    def dis_index(self, d: np.ndarray, activity: np.ndarray) -> np.ndarray:
        """Index into ``dis_lo`` / ``dis_span``: the near range below the activity's threshold,
        else the far range."""
        return activity * 2 + (d >= np.take(self.threshold, activity))

    def disengagement(self, d: np.ndarray, activity: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Uniform (from the low bits of ``h``) in the range :meth:`dis_index` picks."""
        idx = self.dis_index(d, activity)
        return np.take(self.dis_lo, idx) + rng.low_uniform(h) * np.take(self.dis_span, idx)

    def r2(self, a: np.ndarray, dis: np.ndarray) -> np.ndarray:
        """P2's reward after a successful last step: ``literal`` Eq. 6, -(1 - A) x
        disengagement, or ``product``, A x disengagement (docs/simulation.md)."""
        return -(1.0 - a) * dis if self.cfg.r2_form == "literal" else a * dis

    def stop_code(self, x, y, fx, fy, d, alpha, activity) -> np.ndarray:
        """Outcome of stopping with the user at (x, y) facing (fx, fy): too_close, too_far
        (of the stopping range), out_of_view, behind, in that order; else success."""
        code = np.full(len(x), SUCCESS, dtype=np.int64)
        code[-(fx * x + fy * y) < self.cos_behind * d] = BEHIND
        code[np.abs(alpha) > self.half_fov] = OUT_OF_VIEW
        code[d > np.take(self.stop_hi, activity)] = TOO_FAR
        code[d < np.take(self.stop_lo, activity)] = TOO_CLOSE
        return code


@dataclass
class Batch:
    """The state of a batch of episodes, the user in the robot's frame (equal-length arrays)."""

    key: np.ndarray
    """uint64 episode keys: every random draw is a hash of (key, counter)."""
    t: np.ndarray
    """uint64 steps taken in the episode."""
    activity: np.ndarray
    """int64 target activity."""
    stop_lo: np.ndarray
    """The activity's stopping range, per row (read every step)."""
    stop_hi: np.ndarray
    x: np.ndarray
    """Shoulder centre ahead of the robot (m)."""
    y: np.ndarray
    """Shoulder centre to the robot's left (m)."""
    fx: np.ndarray
    """Unit vector the user faces, robot frame."""
    fy: np.ndarray
    d: np.ndarray
    """Distance to the shoulder centre (m)."""
    alpha: np.ndarray
    """Bearing atan2(y, x) (rad)."""

    @classmethod
    def at(cls, world: World, key, t, activity, x, y, fx, fy) -> Batch:
        """Episodes ``key`` at step ``t`` with the user at (x, y) facing (fx, fy)."""
        d = distance(x, y)
        return cls(key=np.asarray(key, np.uint64), t=t, activity=activity,
                   stop_lo=world.stop_lo[activity], stop_hi=world.stop_hi[activity],
                   x=x, y=y, fx=fx, fy=fy, d=d, alpha=np.arctan2(y, x))

    def __len__(self) -> int:
        return len(self.key)

    def take(self, idx: np.ndarray) -> Batch:
        return Batch(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    def put(self, idx: np.ndarray, other: Batch) -> None:
        for f in fields(self):
            getattr(self, f.name)[idx] = getattr(other, f.name)


def obs_bounds(cfg: SimConfig) -> tuple[np.ndarray, np.ndarray]:
    """The observation space's (low, high): every state an episode can reach, its distance
    at most one step beyond ``too_far_m`` (the exported sidecar gives a robot the same)."""
    d_max = cfg.too_far_m + cfg.step_m
    xy = d_max + cfg.shoulder_width_m
    high = np.array([d_max, np.pi, xy, xy, xy, xy] + [1.0] * N_ACT, dtype=np.float32)
    low = np.concatenate([[0.0], -high[1:6], np.zeros(N_ACT)]).astype(np.float32)
    return low, high


def distance(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """sqrt(x^2 + y^2) (not ``np.hypot``: this form is correctly rounded per operation, so it
gives the same bits at any batch size)."""
    return np.sqrt(x * x + y * y)


def checked_actions(actions, n: int, k: int, expected) -> np.ndarray:
    """``actions`` as ``n`` int64 indices in 0..k-1, else a ValueError ``expected(actions)``
    (built only then). A float or string is refused, not cast (0.7 -> 0), and a negative index
    is not read from the end, as a Discrete space refuses them."""
    a = np.asarray(actions)
    if a.shape != (n,) or a.dtype.kind not in "iu" or (a.size and (a.min() < 0 or a.max() >= k)):
        raise ValueError(expected(actions))
    return a.astype(np.int64, copy=False)


def reset_activity(options, n: int, allowed: tuple[str, ...] = ("activity",)) -> np.ndarray | None:
    """The activity a reset's ``options`` fix (None: each episode draws its own), refusing
    keys other than ``allowed``: a typo would otherwise draw the activity at random."""
    opts = dict(options or {})
    if unknown := sorted(set(opts) - set(allowed)):
        # a reset_mask (Gymnasium's partial reset) would reset every row here: say so
        raise ValueError(f"options: expected {' and '.join(map(repr, allowed))}, got {', '.join(unknown)}")
    return fixed_activities(opts.get("activity"), n)


def fixed_activities(activity: np.ndarray | int | None, n: int) -> np.ndarray | None:
    """``activity`` (an int or one per row) as ``n`` checked activity indices; None stays None
    (each episode draws its own)."""
    if activity is None:
        return None
    given = np.asarray(activity)
    if given.dtype.kind not in "iu" or given.ndim > 1 or given.size not in (1, n):
        raise ValueError(f"activity: expected an integer in 0..{N_ACT - 1} ({', '.join(ACTIVITIES)})"
                         f"{f' or {n} of them, one per env' if n > 1 else ''}, got {activity!r}")
    act = np.broadcast_to(given.astype(np.int64), (n,)).copy()
    if act.size and (act.min() < 0 or act.max() >= N_ACT):
        raise ValueError(f"activity must be in 0..{N_ACT - 1}, got {np.unique(act).tolist()}")
    return act


def start(world: World, keys: np.ndarray, activity: np.ndarray | int | None = None) -> tuple[Batch, np.ndarray, np.ndarray, np.ndarray]:
    """New episodes for ``keys``: the batch, its first observations, A(0) and disengagement(0)."""
    cfg = world.cfg
    keys = np.asarray(keys, dtype=np.uint64)
    n = len(keys)
    u_act, u_gap, u_bear, u_face = rng.uniforms16(rng.mix(keys, rng.RESET_COUNTER))
    act = fixed_activities(activity, n)
    if act is None:
        act = np.minimum((u_act * N_ACT).astype(np.int64), N_ACT - 1)
    if cfg.start == "room":  # uniform over the disc's area, any bearing, any facing
        r_lo, r_hi = cfg.shoulder_width_m, cfg.room_radius_m
        d0 = np.sqrt(r_lo * r_lo + u_gap * (r_hi * r_hi - r_lo * r_lo))
        bearing, facing = (2.0 * u_bear - 1.0) * np.pi, (2.0 * u_face - 1.0) * np.pi
    else:
        gap_lo, gap_hi = cfg.start_gap_m
        d0 = world.stop_hi[act] + gap_lo + u_gap * (gap_hi - gap_lo)
        bearing = (2.0 * u_bear - 1.0) * np.deg2rad(cfg.start_bearing_deg)
        facing = bearing + np.pi + (2.0 * u_face - 1.0) * np.deg2rad(cfg.start_facing_spread_deg)
    b = Batch.at(world, keys, np.zeros(n, np.uint64), act, d0 * np.cos(bearing),
                 d0 * np.sin(bearing), np.cos(facing), np.sin(facing))
    obs, a, dis = observe(world, b)
    return b, obs, a, dis


def observe(world: World, b: Batch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A fresh (n, 12) float32 observation of every row, A(t) and disengagement(t)."""
    d = b.d
    h = rng.mix(b.key, b.t)
    rows, a = world.recognition(d, b.activity, h)
    obs = np.take(world.obs_rows, rows, axis=0)
    hw = 0.5 * world.cfg.shoulder_width_m
    # the user's left is +90 deg from their facing: L = c + hw (-fy, fx), R = c - hw (-fy, fx)
    gx = b.fx * hw
    gy = b.fy * hw
    obs[:, 0] = d
    obs[:, 1] = b.alpha
    np.add(b.x, gy, out=obs[:, 2], casting="same_kind")
    np.subtract(b.y, gx, out=obs[:, 3], casting="same_kind")
    np.subtract(b.x, gy, out=obs[:, 4], casting="same_kind")
    np.add(b.y, gx, out=obs[:, 5], casting="same_kind")
    return obs, a, world.disengagement(d, b.activity, h)


def step(world: World, b: Batch, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One P1 step of every row, in place: (obs, r1, end_code, A(t), disengagement(t))."""
    cfg = world.cfg
    c = np.take(world.rot_c, actions)
    s = np.take(world.rot_s, actions)
    x = b.x - np.take(world.move, actions)
    y = b.y
    # the robot turning by +theta turns the world by -theta in its frame
    b.x = c * x + s * y
    b.y = c * y - s * x
    fx, fy = b.fx, b.fy
    b.fx = c * fx + s * fy
    b.fy = c * fy - s * fx
    b.t += np.uint64(1)
    d_prev, alpha_prev = b.d, b.alpha
    d = b.d = distance(b.x, b.y)
    b.alpha = np.arctan2(b.y, b.x)
    obs, a, dis = observe(world, b)
    delta = d - d_prev
    penalty = a + delta if cfg.r1_distance_term == "magnitude" else a - delta
    reward = np.where(delta > NO_CHANGE_M, -penalty, 0.0) - cfg.r1_step_cost
    # stepping closer while below the range: reachable only from a start inside or below it
    # ("room" starts); a robot that started too close may still turn and walk away
    too_close = (d < b.stop_lo) & (delta < -NO_CHANGE_M)
    in_range = (d >= b.stop_lo) & (d <= b.stop_hi)
    too_far = d > cfg.too_far_m
    # every_step: the user left the field of view on this step
    lost = ((np.abs(alpha_prev) <= world.half_fov) & (np.abs(b.alpha) > world.half_fov)
            if cfg.view_check == "every_step" else np.zeros(len(d), dtype=bool))
    done = in_range | too_close | too_far | lost | (b.t >= np.uint64(cfg.max_steps))
    code = np.zeros(len(d), dtype=np.int64)
    if done.any():
        idx = np.flatnonzero(done)
        code[idx] = terminal_codes(world, b, idx, in_range[idx], too_far[idx], too_close[idx],
                                   lost[idx])
        reward[idx] = np.where(code[idx] == SUCCESS, cfg.r1_success, cfg.r1_failure)
    return obs, reward, code, a, dis


def terminal_codes(world: World, b: Batch, idx: np.ndarray, in_range: np.ndarray,
                   too_far: np.ndarray, too_close: np.ndarray, lost: np.ndarray) -> np.ndarray:
    """End codes of the ended rows ``idx``: in the stopping range the stopping rule decides;
    elsewhere too_far, too_close, then a user lost from view; else the step limit (timeout)."""
    code = np.where(too_far, TOO_FAR, np.where(too_close, TOO_CLOSE, np.where(lost, OUT_OF_VIEW, TIMEOUT)))
    ir = idx[in_range]
    if ir.size:
        code[in_range] = world.stop_code(b.x[ir], b.y[ir], b.fx[ir], b.fy[ir], b.d[ir],
                                         b.alpha[ir], b.activity[ir])
    return code
