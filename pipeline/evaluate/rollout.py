"""The test episodes: P1 navigates, then every last-step method acts from the same hand-over.

Each slot of a vector environment plays exactly one episode (later auto-reset episodes are
ignored), so short episodes are not over-represented. Each last-step method is applied with
``apply_last_step`` to the same hand-over states, whose random draws are a fixed function of
the state: the methods of Table 4 are compared on common random numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from approach_rl import ACTIVITIES, seeding
from approach_rl.evaluate.config import EvaluateConfig
from approach_rl.evaluate.schema import LAST_STEP_METHODS, P1_ACTION_LETTERS, ZONES_M, ls

RESET_SEED_SPACING = 10_000_000
"""Test reset seeds are ``seed * SPACING + episode``: with the default seed 900,001 they start
near 9e12, far above every training reset seed (train-policy's lie below 1e9)."""


@dataclass
class Rollout:
    """The per-episode table and what Fig. 3 needs to draw a few episodes."""

    episodes: pd.DataFrame
    examples: list[dict[str, Any]] = field(default_factory=list)


def _oracle_actions(states: Any, world: Any) -> np.ndarray:
    """Arg-max of the exact expected last-step reward under the user model."""
    from approach_rl.sim import oracle

    expected = oracle.expected_last_step_rewards(states, world=world)
    return np.asarray(expected).argmax(axis=1).astype(np.int64)


def _last_step_actions(method: str, states: Any, world: Any, p2: Any, cfg: EvaluateConfig,
                       random_actions: np.ndarray, batch: int = 0) -> np.ndarray:
    m = len(states)
    if method == "Random":
        return random_actions
    if method.isdigit():
        return np.full(m, int(method), dtype=np.int64)
    if method == "P2":
        g = None if cfg.greedy else seeding.rng(cfg.seed, "evaluate", "p2", batch)
        return np.asarray(p2.act(states.obs, greedy=cfg.greedy, rng=g), dtype=np.int64)
    return _oracle_actions(states, world)


def _play_p1(env: Any, p1: Any, *, seed: int, cfg: EvaluateConfig) -> dict[str, Any]:
    """One P1 episode per slot; per-slot outcomes, actions and hand-over states."""
    from approach_rl.sim.last_step import HandoverStates

    obs, info = env.reset(seed=int(seed))
    n = obs.shape[0]
    out: dict[str, Any] = {
        "start_obs": obs.copy(),
        "activity": np.asarray(info["activity"], dtype=np.int64).copy(),
        "end_code": np.zeros(n, np.int64),
        "steps": np.zeros(n, np.int64),
        "distance": np.full(n, np.nan),
        "A": np.full(n, np.nan),
        "disengagement": np.full(n, np.nan),
        "zones": np.zeros((len(ZONES_M), n), np.int64),
        "forward": np.zeros(n, np.int64),
        "actions": [[] for _ in range(n)],
    }
    edges = np.array([hi for _, hi in ZONES_M.values()])
    states: list[Any] = []
    rows: list[np.ndarray] = []
    alive = np.ones(n, dtype=bool)
    # the batch's reset seed is in the stream, so batches never reuse one another's draws
    g = None if cfg.greedy else seeding.rng(cfg.seed, "evaluate", "p1", seed)
    for _ in range(cfg.max_steps):
        actions = np.asarray(p1.act(obs, greedy=cfg.greedy, rng=g), dtype=np.int64)
        obs, _, _, _, info = env.step(actions)
        idx = np.flatnonzero(alive)
        d = np.asarray(info["distance"])[idx]
        zone = np.searchsorted(edges, d, side="right")
        np.add.at(out["zones"], (np.minimum(zone, len(ZONES_M) - 1), idx), 1)
        out["forward"][idx] += actions[idx] == 0
        out["steps"][idx] += 1
        for i, a in zip(idx, actions[idx], strict=True):
            out["actions"][i].append(P1_ACTION_LETTERS[a])
        code = np.asarray(info["end_code"])
        ended = alive & (code != 0)
        if ended.any():
            e = np.flatnonzero(ended)
            out["end_code"][e] = code[e]
            for key in ("distance", "A", "disengagement"):
                out[key][e] = np.asarray(info[key])[e]
            states.append(info["final_state"].take(e))
            rows.append(e)
            alive &= ~ended
        if not alive.any():
            break
    # a slot still running at the safety bound counts as a timeout where it stands
    from approach_rl.sim import END_REASONS

    still = np.flatnonzero(alive)
    out["end_code"][still] = END_REASONS.index("timeout")
    out["distance"][still] = np.asarray(info["distance"])[still]
    if states:
        order = np.argsort(np.concatenate(rows), kind="stable")
        out["states"] = HandoverStates.concat(states).take(order)
        out["state_rows"] = np.concatenate(rows)[order]
    return out


def play(cfg: EvaluateConfig, *, world: Any, p1: Any, p2: Any) -> Rollout:
    """All test episodes: ``world`` is the policy stage's World (sim config, user model,
    predictions); ``p1``/``p2`` loaded policies (``act(obs, greedy, rng)``)."""
    from approach_rl.sim import END_REASONS
    from approach_rl.sim.last_step import apply_last_step
    from approach_rl.sim.vector import ApproachVectorEnv

    sim_cfg = world.sim_config
    frames, examples = [], []
    # one draw per test episode, so the batch size never changes which step Random takes
    random_actions = seeding.rng(cfg.seed, "evaluate", "random-last-step").integers(
        0, len(sim_cfg.last_steps_m), cfg.episodes)
    done = 0
    while done < cfg.episodes:
        n = min(cfg.batch_episodes, cfg.episodes - done)
        env = ApproachVectorEnv(n, config=sim_cfg, user_model=world.user_model,
                                predictions=world.predictions)
        r = _play_p1(env, p1, seed=cfg.seed * RESET_SEED_SPACING + done, cfg=cfg)
        frame = _p1_frame(r, first=done, sim_cfg=sim_cfg, end_reasons=END_REASONS)
        success = r["end_code"] == END_REASONS.index("success")
        handed = np.flatnonzero(success)
        final_zone_d = np.full(n, np.nan)
        step_m = np.zeros(n)
        if handed.size:
            pos = {row: k for k, row in enumerate(r["state_rows"])}
            states = r["states"].take(np.array([pos[i] for i in handed]))
            for method in LAST_STEP_METHODS:
                actions = _last_step_actions(method, states, env.world, p2, cfg,
                                             random_actions[done + handed], batch=done)
                res = apply_last_step(states, actions, world=env.world)
                cols = {"action": actions, "end_reason": np.asarray(END_REASONS, dtype=object)[
                    np.asarray(res["end_code"])], "success": res["success"],
                    "distance_m": res["distance"], "disengagement": res["disengagement"],
                    "A": res["A"], "reward": res["reward"]}
                for fld, v in cols.items():
                    full = _empty(fld, n)
                    full[handed] = v
                    frame[ls(method, fld)] = full
                if method == "P2":
                    final_zone_d[handed] = res["distance"]
                    step_m[handed] = np.asarray(sim_cfg.last_steps_m)[actions]
        for method in LAST_STEP_METHODS:
            if ls(method, "action") not in frame:  # P1 handed nothing over in this batch
                for fld in ("action", "end_reason", "success", "distance_m", "disengagement",
                            "A", "reward"):
                    frame[ls(method, fld)] = _empty(fld, n)
            frame[ls(method, "action")] = pd.array(frame[ls(method, "action")], dtype="Int64")
        # P2's last step is one more position for the proxemic zones
        edges = np.array([hi for _, hi in ZONES_M.values()])
        zone = np.minimum(np.searchsorted(edges, np.nan_to_num(final_zone_d), side="right"),
                          len(ZONES_M) - 1)
        for k, z in enumerate(ZONES_M):
            frame[f"steps_{z}"] = r["zones"][k] + (np.isfinite(final_zone_d) & (zone == k))
        frame["path_length_m"] = r["forward"] * sim_cfg.step_m + step_m
        frames.append(frame)
        examples += _examples(frame, r, limit=cfg.trajectories - len(examples),
                              seen={e["activity"] for e in examples})
        done += n
    return Rollout(pd.concat(frames, ignore_index=True), examples)


def _empty(fld: str, n: int) -> np.ndarray:
    """A last-step column before filling: empty where P1 failed (no hand-over)."""
    if fld == "success":
        return np.zeros(n, dtype=bool)
    if fld == "end_reason":
        return np.full(n, None, dtype=object)
    return np.full(n, np.nan)


def _p1_frame(r: dict[str, Any], *, first: int, sim_cfg: Any,
              end_reasons: tuple[str, ...]) -> pd.DataFrame:
    n = len(r["end_code"])
    o = r["start_obs"]
    reasons = np.asarray(end_reasons, dtype=object)[r["end_code"]]
    return pd.DataFrame({
        "episode": np.arange(first, first + n), "seed": 0,
        "activity": np.asarray(ACTIVITIES, dtype=object)[r["activity"]],
        "start_d_m": o[:, 0], "start_alpha_rad": o[:, 1], "start_rs_x": o[:, 2],
        "start_rs_y": o[:, 3], "start_ls_x": o[:, 4], "start_ls_y": o[:, 5],
        "p1_actions": ["".join(a) for a in r["actions"]], "p1_steps": r["steps"],
        "p1_end_reason": reasons, "p1_success": reasons == "success",
        "p1_distance_m": r["distance"], "p1_disengagement": r["disengagement"], "p1_A": r["A"],
    })


def _examples(frame: pd.DataFrame, r: dict[str, Any], *, limit: int,
              seen: set[str]) -> list[dict[str, Any]]:
    """A few episodes for Fig. 3: one per activity, successful ones first."""
    out: list[dict[str, Any]] = []
    if limit <= 0:
        return out
    order = np.argsort(~frame["p1_success"].to_numpy(bool), kind="stable")
    for i in order:
        act = frame["activity"].iat[i]
        if act in seen:
            continue
        seen.add(act)
        p2 = frame[ls("P2", "action")].iat[i]
        out.append({"activity": act, "start_obs": r["start_obs"][i].tolist(),
                    "p1_actions": frame["p1_actions"].iat[i],
                    "p2_action": None if pd.isna(p2) else int(p2),
                    "end_reason": frame[ls("P2", "end_reason")].iat[i]
                    if frame["p1_success"].iat[i] else frame["p1_end_reason"].iat[i]})
        if len(out) >= limit:
            break
    return out
