"""The one rollout: play an actor (a policy or a navigator) from new episodes until each ends.

P1's training batches, P1's test, the hand-overs LastStep starts from and evaluate's test
episodes all go through :func:`play`, so an episode means the same thing everywhere. It runs
the batch kernel of :mod:`approach_rl.sim.core` without auto-reset: a row leaves the batch on
the step its episode ends, so every key plays exactly one episode (short episodes are not
over-represented) and no work is spent on episodes nobody reads.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from approach_rl.errors import ApproachRLError
from approach_rl.sim import core, rng
from approach_rl.sim.last_step import HandoverStates

Actor = Callable[[np.ndarray], np.ndarray]
"""Maps an observation batch (n, 12) float32 to P1 action indices (n,)."""


@dataclass
class Played:
    """One finished episode per key (arrays over episodes; per-step arrays are (T, n))."""

    activity: np.ndarray
    start_obs: np.ndarray
    end_code: np.ndarray
    """Index into ``core.END_REASONS`` (never 0: every episode ended)."""
    steps: np.ndarray
    total_reward: np.ndarray
    distance: np.ndarray
    """At the last step, as are ``A`` and ``disengagement``."""
    A: np.ndarray
    disengagement: np.ndarray
    final: HandoverStates
    """Every episode's final state: a hand-over state where it ended in success."""
    actions: np.ndarray
    """(T, n) int64 action taken at step t, -1 once the episode had ended."""
    distances: np.ndarray
    """(T, n) distance after step t, NaN once the episode had ended."""
    obs: np.ndarray | None = None
    """(T, n, 12) float32 observation each action was chosen on (``trace=True``)."""
    rewards: np.ndarray | None = None
    """(T, n) r1 of each step, 0 once ended (``trace=True``)."""

    @property
    def success(self) -> np.ndarray:
        return self.end_code == core.SUCCESS

    @property
    def alive(self) -> np.ndarray:
        """(T, n) whether step t belongs to the episode."""
        return self.actions >= 0


REGION = 1 << 40
"""Episode i of a batch started at seed s has the key of seed s + i (:func:`seed_keys`), so each training seed
owns the block of seeds [2 seed REGION, (2 seed + 1) REGION) and each test seed the block
[(2 t + 1) REGION, (2 t + 2) REGION): training and test worlds never coincide."""


def train_reset_seed(seed: int, update: int, num_envs: int) -> int:
    """The first episode seed of training update ``update``: its episodes take the next block."""
    return 2 * seed * REGION + update * num_envs


def eval_reset_seed(test_seed: int) -> int:
    """The first episode seed of the test episodes (an odd block: never a training seed)."""
    return (2 * test_seed + 1) * REGION


def seed_keys(seed: int, n: int) -> np.ndarray:
    """The keys of episodes ``seed .. seed + n - 1``: those a vector env reset with ``seed``
    (or single envs reset with ``seed + i``) starts."""
    return rng.episode_keys(rng.seed_key(np.arange(n, dtype=object) + int(seed)),
                            np.zeros(n, dtype=np.uint64))


def _refused(world: core.World, n: int):
    """The error for an actor's reply to ``n`` observations that is not ``n`` actions."""
    def message(got) -> str:
        a = np.asarray(got)
        span = f", {a.min()}..{a.max()}" if a.size and a.dtype.kind in "iuf" else ""
        return (f"the navigator or policy played: expected {n} integer actions in 0..{len(world.move) - 1} "
                f"({', '.join(world.cfg.actions)}) for {n} observations, got {a.dtype} of shape "
                f"{a.shape}{span} (a policy net gives logits: pass the net itself as the navigator, or its .act)")
    return message


def play(world: core.World, keys: np.ndarray, actor: Actor, *,
         activity: np.ndarray | int | None = None, trace: bool = False) -> Played:
    """Start one episode per key and step ``actor`` until every one has ended.

    The kernel ends each episode by ``max_steps`` (a timeout) at the latest, so this always
    returns. ``trace=True`` also keeps the observations and rewards of every step (training).
    """
    keys = np.asarray(keys, dtype=np.uint64)
    n, horizon = len(keys), world.cfg.max_steps
    b, obs, a0, dis0 = core.start(world, keys, activity)
    out = Played(
        activity=b.activity.copy(), start_obs=obs.copy(), end_code=np.zeros(n, np.int64),
        steps=np.zeros(n, np.int64), total_reward=np.zeros(n), distance=b.d.copy(), A=a0,
        disengagement=dis0, final=HandoverStates.zeros(n),
        actions=np.full((horizon, n), -1, np.int64), distances=np.full((horizon, n), np.nan),
        obs=np.zeros((horizon, n, core.OBS_DIM), np.float32) if trace else None,
        rewards=np.zeros((horizon, n)) if trace else None,
    )
    rows = np.arange(n)
    for t in range(horizon):
        if not rows.size:
            break
        act = core.checked_actions(actor(obs), rows.size, len(world.move), _refused(world, rows.size))
        if trace:
            out.obs[t, rows] = obs
        obs, reward, code, a, dis = core.step(world, b, act)
        out.actions[t, rows] = act
        out.distances[t, rows] = b.d
        out.total_reward[rows] += reward
        if trace:
            out.rewards[t, rows] = reward
        ended = code != 0
        if ended.any():
            e, who = np.flatnonzero(ended), rows[ended]
            out.end_code[who], out.steps[who] = code[e], t + 1
            out.distance[who], out.A[who], out.disengagement[who] = b.d[e], a[e], dis[e]
            out.final.put(who, HandoverStates.from_batch(b, e, obs[e]))
            keep = ~ended
            rows, b, obs = rows[keep], b.take(keep), obs[keep]
    return out


def generate_handovers(world: core.World, keys: np.ndarray, navigator: Actor, *,
                       activity: np.ndarray | int | None = None) -> HandoverStates:
    """One hand-over state per key: where ``navigator``'s first successful approach ended.

    Attempt a of key k is the episode with key mix(k, NAV_COUNTER + a); failed rows try again,
    so each row's state depends on its own key only (given a navigator that treats rows
    independently) and P2 only ever starts where an approach succeeded.
    """
    keys = np.asarray(keys, dtype=np.uint64)
    n = len(keys)
    act = None if activity is None else np.broadcast_to(np.asarray(activity, np.int64), (n,))
    out = HandoverStates.zeros(n)
    pending = np.arange(n)
    for attempt in range(world.cfg.navigator_max_attempts):
        if not pending.size:
            return out
        ep = play(world, rng.mix(keys[pending], np.uint64(rng.NAV_COUNTER + attempt)), navigator,
                  activity=None if act is None else act[pending])
        ok = ep.success
        out.put(pending[ok], ep.final.take(np.flatnonzero(ok)))
        pending = pending[~ok]
    if pending.size:
        codes = np.bincount(ep.end_code[~ok], minlength=len(core.END_REASONS))
        how = ", ".join(f"{100 * c / codes.sum():.0f}% {core.END_REASONS[i]}"
                        for i, c in enumerate(codes) if c)
        raise ApproachRLError(
            f"the navigator failed {world.cfg.navigator_max_attempts} approaches in a row for "
            f"{pending.size} of {n} hand-overs (the last tries ended {how}); expected it to reach "
            "a stopping range: a P1 that rarely succeeds (see its test success), or [sim] settings no "
            "approach can meet (max_steps, fov_deg, start, room_radius_m) do this; "
            "[sim] navigator_max_attempts sets the tries")
    return out
