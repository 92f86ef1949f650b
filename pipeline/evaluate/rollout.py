"""The test episodes: P1 navigates, then every last-step method acts from the same hand-over.

Each test episode is played once by ``sim.rollout.play``. Each last-step method is applied with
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
from approach_rl.evaluate.schema import LOOKUP_BAND_M, ZONES_M, last_step_methods, ls
from approach_rl.sim import core, oracle, rollout
from approach_rl.sim.last_step import apply_last_step


@dataclass
class Rollout:
    """The per-episode table and what Fig. 3 needs to draw a few episodes."""

    episodes: pd.DataFrame
    examples: list[dict[str, Any]] = field(default_factory=list)


def _last_step_actions(method: str, states: Any, world: Any, p2: Any, cfg: EvaluateConfig,
                       draws: dict[str, np.ndarray]) -> np.ndarray:
    """``draws``: the batch's hand-overs' rows of the per-episode draws (:func:`play`)."""
    m = len(states)
    if method == "Random":
        return draws["Random"]
    if method.isdigit():
        return np.full(m, int(method), dtype=np.int64)
    if method in ("P2", "P2 sampled"):
        greedy = cfg.greedy and method == "P2"
        return np.asarray(p2.act(states.obs, greedy=greedy, u=None if greedy else draws["P2 sampled"]),
                          dtype=np.int64)
    if method == "Bayes":
        return oracle.bayes_actions(states, world=world).astype(np.int64)
    return oracle.oracle_actions(states, world=world).astype(np.int64)


def test_keys(cfg: EvaluateConfig, first: int, n: int) -> np.ndarray:
    """The keys of test episodes ``first`` .. ``first + n - 1``: episode i is seed
    ``eval_reset_seed(cfg.seed) + i``, the worlds train-policy tests on."""
    return rollout.seed_keys(rollout.eval_reset_seed(cfg.seed) + first, n)


def play(cfg: EvaluateConfig, *, world: Any, p1: Any, p2: Any) -> Rollout:
    """All test episodes: ``world`` is the policy stage's World (sim config, user model,
    predictions); ``p1``/``p2`` loaded policies (``act(obs, greedy, rng)``). Test episode i has
    the key of seed ``eval_reset_seed(cfg.seed) + i``: the worlds train-policy tests on."""
    sim_cfg = world.sim_config
    w = world.sim
    frames, examples = [], []
    # one draw per test episode, so the batch size never changes which step Random takes or
    # which one P2 samples
    draws = {"Random": seeding.rng(cfg.seed, "evaluate", "random-last-step").integers(
                 0, len(w.last_steps), cfg.episodes),
             "P2 sampled": seeding.rng(cfg.seed, "evaluate", "P2 sampled").random(cfg.episodes)}
    edges = np.array([hi for _, hi in ZONES_M.values()])
    reasons = np.asarray(core.END_REASONS, dtype=object)
    done = 0
    while done < cfg.episodes:
        n = min(cfg.batch_episodes, cfg.episodes - done)
        # the batch's first episode is in the stream, so batches never reuse one another's draws
        g = None if cfg.greedy else seeding.rng(cfg.seed, "evaluate", "p1", done)
        ep = rollout.play(w, test_keys(cfg, done, n),
                          lambda obs, g=g: p1.act(obs, greedy=cfg.greedy, rng=g))
        frame = _p1_frame(ep, first=done, letters=sim_cfg.action_letters)
        handed = np.flatnonzero(ep.success)
        states = ep.final.take(handed)
        final_d = np.full(n, np.nan)
        step_m = np.zeros(n)
        predicted = np.full(n, None, dtype=object)
        predicted[handed] = np.asarray(ACTIVITIES, dtype=object)[states.obs[:, 6:].argmax(axis=1)]
        frame["handover_predicted"] = predicted
        batch_draws = {k: v[done + handed] for k, v in draws.items()}
        for method in last_step_methods(len(w.last_steps)):
            if method.startswith("Lookup"):  # fitted on every batch's hand-overs: filled in below
                continue
            actions = _last_step_actions(method, states, w, p2, cfg, batch_draws)
            res = apply_last_step(states, actions, world=w)
            cols = {"action": actions, "end_reason": reasons[res["end_code"]],
                    "success": res["success"], "distance_m": res["distance"],
                    "disengagement": res["disengagement"], "A": res["A"], "reward": res["reward"]}
            for fld, v in cols.items():
                full = _empty(fld, n)
                full[handed] = v
                frame[ls(method, fld)] = full
            frame[ls(method, "action")] = pd.array(frame[ls(method, "action")], dtype="Int64")
            if method == "P2":
                final_d[handed] = res["distance"]
                step_m[handed] = res["step_m"]
        # where P1+P2 stood after each action: P1's steps, then P2's last step
        zone = np.searchsorted(edges, ep.distances, side="right")
        last = np.searchsorted(edges, np.nan_to_num(final_d), side="right")
        for k, z in enumerate(ZONES_M):
            at = np.minimum(zone, len(ZONES_M) - 1) == k
            frame[f"steps_{z}"] = (at & ep.alive).sum(axis=0) + (
                np.isfinite(final_d) & (np.minimum(last, len(ZONES_M) - 1) == k))
        moved = np.where(ep.alive, np.take(w.move, np.maximum(ep.actions, 0)), 0.0)
        frame["path_length_m"] = moved.sum(axis=0) + step_m
        frames.append(frame)
        examples += _examples(frame, ep, limit=cfg.trajectories - len(examples),
                              seen={e["activity"] for e in examples})
        done += n
    return Rollout(_with_lookup(pd.concat(frames, ignore_index=True), len(w.last_steps)),
                   examples)


def _with_lookup(df: pd.DataFrame, n_steps: int) -> pd.DataFrame:
    """The lookup methods' columns: in every hand-over, the constant last step with the best
    mean reward over the hand-overs in the same cell: ``Lookup``'s cells are the predicted
    activities, ``Lookup+d``'s also the hand-over distance's band (``LOOKUP_BAND_M``). Fitted
    on the test hand-overs themselves, which can only flatter the baselines, not P2."""
    reward = np.stack([df[ls(str(j), "reward")].to_numpy(float) for j in range(n_steps)], axis=1)
    handed = df["p1_success"].to_numpy(bool)
    pred = pd.factorize(df["handover_predicted"])[0].astype(np.int64)  # -1 where P1 failed
    band = np.floor(np.nan_to_num(df["p1_distance_m"].to_numpy(float)) / LOOKUP_BAND_M).astype(np.int64)
    values = {fld: np.stack([df[ls(str(j), fld)].to_numpy(object) for j in range(n_steps)], axis=1)
              for fld in ("action", "end_reason", "success", "distance_m", "disengagement", "A", "reward")}
    cols = {}
    # a cell per predicted activity, and per activity and band (codes, not strings: numpy 1.x
    # has no str + str array loop)
    for method, cell in (("Lookup", pred), ("Lookup+d", pred * (1 << 20) + band)):
        choice = np.full(len(df), -1, dtype=np.int64)
        for k in pd.unique(cell[handed]):
            rows = handed & (cell == k)
            choice[rows] = int(np.argmax(reward[rows].mean(axis=0)))
        rows = np.flatnonzero(choice >= 0)
        for fld, v in values.items():
            col = _empty(fld, len(df))
            col[rows] = v[rows, choice[rows]]
            cols[ls(method, fld)] = col
    out = df.assign(**cols)
    for method in ("Lookup", "Lookup+d"):
        out[ls(method, "action")] = pd.array(out[ls(method, "action")], dtype="Int64")
    return out


def _empty(fld: str, n: int) -> np.ndarray:
    """A last-step column before filling: empty where P1 failed (no hand-over)."""
    if fld == "success":
        return np.zeros(n, dtype=bool)
    if fld == "end_reason":
        return np.full(n, None, dtype=object)
    return np.full(n, np.nan)


def _p1_frame(ep: rollout.Played, *, first: int, letters: str) -> pd.DataFrame:
    n = len(ep.end_code)
    o = ep.start_obs
    reasons = np.asarray(core.END_REASONS, dtype=object)[ep.end_code]
    letters = np.asarray([*letters, ""], dtype=object)  # index -1 (ended) is the empty letter
    return pd.DataFrame({
        "episode": np.arange(first, first + n), "seed": 0,
        "activity": np.asarray(ACTIVITIES, dtype=object)[ep.activity],
        "start_d_m": o[:, 0], "start_alpha_rad": o[:, 1], "start_rs_x": o[:, 2],
        "start_rs_y": o[:, 3], "start_ls_x": o[:, 4], "start_ls_y": o[:, 5],
        "p1_actions": ["".join(col) for col in letters[ep.actions].T], "p1_steps": ep.steps,
        "p1_end_reason": reasons, "p1_success": reasons == "success",
        "p1_distance_m": ep.distance, "p1_disengagement": ep.disengagement, "p1_A": ep.A,
    })


def _examples(frame: pd.DataFrame, ep: rollout.Played, *, limit: int,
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
        out.append({"activity": act, "start_obs": ep.start_obs[i].tolist(),
                    "p1_actions": frame["p1_actions"].iat[i],
                    "p2_action": None if pd.isna(p2) else int(p2),
                    "end_reason": frame[ls("P2", "end_reason")].iat[i]
                    if frame["p1_success"].iat[i] else frame["p1_end_reason"].iat[i]})
        if len(out) >= limit:
            break
    return out
