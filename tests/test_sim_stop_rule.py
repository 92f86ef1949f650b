"""The stopping rule at its angle limits, and the last step's draws (one more P1 step's)."""

from __future__ import annotations

import numpy as np
from approach_rl.sim import core
from approach_rl.sim.config import SimConfig
from approach_rl.sim.last_step import HandoverStates, apply_last_step
from approach_rl.sim.user_model import UserModel


def _world() -> core.World:
    return core.World.build(user_model=UserModel.paper())


def _stop(world: core.World, alpha: np.ndarray, turned: np.ndarray) -> np.ndarray:
    """Stop codes of users in the middle of PC's stopping range at bearing ``alpha``, facing
    the robot turned away by ``turned`` (rad)."""
    act = np.zeros(len(alpha), dtype=np.int64)
    d = np.full(len(alpha), 0.5 * (world.stop_lo[0] + world.stop_hi[0]))
    x, y = d * np.cos(alpha), d * np.sin(alpha)
    facing = alpha + np.pi + turned
    return world.stop_code(x, y, np.cos(facing), np.sin(facing), d, np.arctan2(y, x), act)


def test_the_field_of_view_edge_on_both_sides():
    world = _world()
    eps = 1e-6
    h = world.half_fov
    alpha = np.array([h - eps, -(h - eps), h + eps, -(h + eps)])
    codes = _stop(world, alpha, np.zeros(4))
    assert codes.tolist() == [core.SUCCESS, core.SUCCESS, core.OUT_OF_VIEW, core.OUT_OF_VIEW]


def test_the_behind_limit_on_both_sides():
    world = _world()
    limit = np.deg2rad(world.cfg.behind_limit_deg)
    eps = np.deg2rad(0.5)
    turned = np.array([limit - eps, -(limit - eps), limit + eps, -(limit + eps), limit / 2 + eps])
    codes = _stop(world, np.zeros(5), turned)
    assert codes.tolist() == [core.SUCCESS, core.SUCCESS, core.BEHIND, core.BEHIND, core.SUCCESS]


def test_a_last_step_as_long_as_a_p1_step_draws_what_that_step_draws():
    # the last step's recognition and disengagement are new draws at step t + 1, not the
    # ones P2 observed at t (that would reward P2 on what it already saw)
    world = core.World.build(SimConfig(last_steps_m=(0.0, 0.4, 0.8)), UserModel.paper())
    keys = np.arange(1, 257, dtype=np.uint64) * np.uint64(7919)
    b, obs, a0, dis0 = core.start(world, keys)
    states = HandoverStates.from_batch(b, np.arange(len(keys)), obs)
    fwd = int(np.flatnonzero(world.move > 0)[0])
    step = int(np.flatnonzero(np.isclose(world.last_steps, world.move[fwd]))[0])
    out = apply_last_step(states, np.full(len(keys), step), world=world)
    obs1, _, _, a1, dis1 = core.step(world, b, np.full(len(keys), fwd))
    assert np.array_equal(out["A"], a1) and np.array_equal(out["disengagement"], dis1)
    assert np.array_equal(out["obs"], obs1)
    assert not np.array_equal(out["disengagement"], dis0)  # the draws did move on
