"""The batch kernel both environments run: start states, observations and P1 steps.

The user stands still in a world frame; the robot starts at its origin heading along +x. The
robot's position and heading change, so distances stay exactly unchanged by a turn (no
rounding makes a turn look like a retreat). Every function works on a :class:`Batch` of any
length, including 1: the single environment is this kernel at batch size 1, which is why it
and the vector twin agree exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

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
# geometry rows of Batch.geo
RX, RY, CH, SH, CX, CY, FX, FY, D = range(9)
# rows of Batch.rel: the user in the robot's frame
XR, YR, FXR, FYR, ALPHA = range(5)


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
    """(3,) forward move of each P1 action."""
    rot_c: np.ndarray
    rot_s: np.ndarray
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
        cfg = config or SimConfig()
        um = _um.resolve(user_model, cfg.user_model)
        pools = _pred.resolve(predictions)
        stop = um.table("stopping_range_m")
        farthest = stop[:, 1].max() + cfg.start_gap_m[1]
        if cfg.too_far_m <= farthest:
            raise ConfigError(
                f"[sim]: too_far_m must exceed the farthest start ({farthest:.2f} m = largest "
                f"stopping range edge + start_gap_m[1]), got {cfg.too_far_m}"
            )
        near, far = um.table("near"), um.table("far")
        lo = np.stack([near[:, 0], far[:, 0]], axis=1).ravel()
        hi = np.stack([near[:, 1], far[:, 1]], axis=1).ravel()
        turn = np.deg2rad(cfg.turn_deg)
        return cls(
            cfg=cfg,
            user_model=um,
            pools=pools,
            stop_lo=stop[:, 0].copy(),
            stop_hi=stop[:, 1].copy(),
            threshold=um.table("threshold_m"),
            dis_lo=lo,
            dis_span=hi - lo,
            move=np.array([cfg.step_m, 0.0, 0.0]),
            rot_c=np.array([1.0, np.cos(turn), np.cos(turn)]),
            rot_s=np.array([0.0, np.sin(turn), -np.sin(turn)]),
            last_steps=np.asarray(cfg.last_steps_m, dtype=np.float64),
            half_fov=float(np.deg2rad(cfg.fov_deg) / 2),
            cos_behind=float(np.cos(np.deg2rad(cfg.behind_limit_deg))),
        )

    @property
    def obs_high(self) -> np.ndarray:
        d_max = self.cfg.too_far_m + self.cfg.step_m
        xy = d_max + self.cfg.shoulder_width_m
        return np.array([d_max, np.pi, xy, xy, xy, xy] + [1.0] * N_ACT, dtype=np.float32)

    @property
    def obs_low(self) -> np.ndarray:
        high = self.obs_high
        return np.concatenate([[0.0], -high[1:6], np.zeros(N_ACT)]).astype(np.float32)

    # -- the user's reaction, shared with the last step ------------------------------------
    def recognition(self, d: np.ndarray, activity: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pool rows drawn at distance ``d`` and A(t) of Eq. 7 / Sect. 4.1."""
        wear = d > self.cfg.wearable_above_m
        rows = self.pools.draw(wear.view(np.int8).astype(np.int64), activity, u)
        scale = np.where(wear, self.cfg.wearable_scale, 1.0 - d / self.cfg.camera_falloff_m)
        return rows, self.pools.max_proba[rows] * scale

    def disengagement(self, d: np.ndarray, activity: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Uniform in the near range below the activity's threshold, else in the far range."""
        idx = activity * 2 + (d >= self.threshold[activity])
        return self.dis_lo[idx] + u * self.dis_span[idx]

    def behind(self, x: np.ndarray, y: np.ndarray, fx: np.ndarray, fy: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Robot behind the user: with the user at (x, y) facing (fx, fy) and the robot at 0."""
        return -(fx * x + fy * y) < self.cos_behind * d


@dataclass
class Batch:
    """The state of a batch of episodes (robot and user in the world frame)."""

    key: np.ndarray
    """uint64 episode keys: every random draw is a hash of (key, counter)."""
    t: np.ndarray
    """uint64 steps taken in the episode."""
    activity: np.ndarray
    """int64 target activity."""
    geo: np.ndarray
    """(9, n) float64: robot x, y, cos/sin heading, user centre x, y, facing x, y, distance."""
    rel: np.ndarray
    """(5, n) float64: the user centre and facing in the robot's frame, and alpha."""

    def __len__(self) -> int:
        return len(self.key)

    def take(self, idx: np.ndarray) -> Batch:
        return Batch(self.key[idx], self.t[idx], self.activity[idx], self.geo[:, idx], self.rel[:, idx])

    def put(self, idx: np.ndarray, other: Batch) -> None:
        self.key[idx] = other.key
        self.t[idx] = other.t
        self.activity[idx] = other.activity
        self.geo[:, idx] = other.geo
        self.rel[:, idx] = other.rel


def start(world: World, keys: np.ndarray, activity: np.ndarray | int | None = None) -> tuple[Batch, np.ndarray, np.ndarray, np.ndarray]:
    """New episodes for ``keys``: the batch, its first observations, A(0) and disengagement(0)."""
    cfg = world.cfg
    n = len(keys)
    u_act, u_gap = rng.uniforms(rng.mix(keys, rng.RESET_COUNTER))
    u_bear, u_face = rng.uniforms(rng.mix(keys, rng.RESET_COUNTER + 1))
    if activity is None:
        act = np.minimum((u_act * N_ACT).astype(np.int64), N_ACT - 1)
    else:
        act = np.broadcast_to(np.asarray(activity, dtype=np.int64), (n,)).copy()
        if act.size and (act.min() < 0 or act.max() >= N_ACT):
            raise ValueError(f"activity must be in 0..{N_ACT - 1}, got {np.unique(act).tolist()}")
    gap_lo, gap_hi = cfg.start_gap_m
    d0 = world.stop_hi[act] + gap_lo + u_gap * (gap_hi - gap_lo)
    bearing = (2.0 * u_bear - 1.0) * np.deg2rad(cfg.start_bearing_deg)
    facing = bearing + np.pi + (2.0 * u_face - 1.0) * np.deg2rad(cfg.start_facing_spread_deg)
    geo = np.zeros((9, n))
    geo[CH] = 1.0
    geo[CX] = d0 * np.cos(bearing)
    geo[CY] = d0 * np.sin(bearing)
    geo[FX] = np.cos(facing)
    geo[FY] = np.sin(facing)
    b = Batch(keys.astype(np.uint64, copy=True), np.zeros(n, np.uint64), act, geo, np.empty((5, n)))
    obs = np.empty((n, OBS_DIM), dtype=np.float32)
    a, dis = observe(world, b, obs)
    return b, obs, a, dis


def observe(world: World, b: Batch, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Write the observation of every row into ``obs``; return A(t) and disengagement(t)."""
    g, r = b.geo, b.rel
    dx = g[CX] - g[RX]
    dy = g[CY] - g[RY]
    np.hypot(dx, dy, out=g[D])
    ch, sh = g[CH], g[SH]
    x = np.multiply(ch, dx, out=r[XR])
    x += sh * dy
    y = np.multiply(ch, dy, out=r[YR])
    y -= sh * dx
    fx = np.multiply(ch, g[FX], out=r[FXR])
    fx += sh * g[FY]
    fy = np.multiply(ch, g[FY], out=r[FYR])
    fy -= sh * g[FX]
    np.arctan2(y, x, out=r[ALPHA])
    hw = 0.5 * world.cfg.shoulder_width_m
    obs[:, 0] = g[D]
    obs[:, 1] = r[ALPHA]
    # the user's left is +90 deg from their facing: L = c + hw * (-fy, fx), R = c - hw * (-fy, fx)
    obs[:, 2] = x + hw * fy
    obs[:, 3] = y - hw * fx
    obs[:, 4] = x - hw * fy
    obs[:, 5] = y + hw * fx
    u_pool, u_dis = rng.uniforms(rng.mix(b.key, b.t))
    rows, a = world.recognition(g[D], b.activity, u_pool)
    obs[:, 6:] = world.pools.proba[rows]
    return a, world.disengagement(g[D], b.activity, u_dis)


def step(world: World, b: Batch, actions: np.ndarray, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One P1 step of every row, in place: (r1, end_code, A(t), disengagement(t))."""
    cfg = world.cfg
    g = b.geo
    mv = world.move[actions]
    c = world.rot_c[actions]
    s = world.rot_s[actions]
    g[RX] += mv * g[CH]
    g[RY] += mv * g[SH]
    ch = g[CH] * c - g[SH] * s
    g[SH] = g[SH] * c + g[CH] * s
    g[CH] = ch
    b.t += np.uint64(1)
    d_prev = g[D].copy()
    a, dis = observe(world, b, obs)
    d = g[D]
    r = b.rel
    in_range = (d >= world.stop_lo[b.activity]) & (d <= world.stop_hi[b.activity])
    code = np.where(
        np.abs(r[ALPHA]) > world.half_fov,
        OUT_OF_VIEW,
        np.where(world.behind(r[XR], r[YR], r[FXR], r[FYR], d), BEHIND, SUCCESS),
    ).astype(np.int64)
    code *= in_range
    code += (d > cfg.too_far_m) * TOO_FAR
    code += ((code == 0) & (b.t >= cfg.max_steps)) * TIMEOUT
    delta = d - d_prev
    if cfg.r1_distance_term == "magnitude":
        shaping = np.where(delta > 0, -a - delta, 0.0)
    else:  # the printed D(t) = d(t-1) - d(t)
        shaping = np.where(delta > 0, -a + delta, 0.0)
    reward = np.where(code == 0, shaping, np.where(code == SUCCESS, cfg.r1_success, cfg.r1_failure))
    return reward, code, a, dis
