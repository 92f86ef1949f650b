"""A synthetic per-episode results table: for tests, and to try the report without training.

The numbers are plausible, not simulated: stopping ranges from the paper's Table 2, a P1 that
succeeds about 85% of the time, last steps that fail when they cross the near edge.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from approach_rl import ACTIVITIES, seeding
from approach_rl.evaluate.schema import ZONES_M, ls
from approach_rl.sim.config import SimConfig

_RANGES_M = {"PC": (0.3, 1.5), "Phone": (1.2, 2.4), "TV": (0.6, 1.8), "Coffee": (1.5, 2.7),
             "Iron": (1.8, 3.0), "Couch": (0.9, 2.1)}
_STEP_M = (0.0, 0.3, 0.6, 0.9)


def fake_episodes(n: int = 600, *, seed: int = 0, seeds: int = 1) -> pd.DataFrame:
    """``n`` episodes per policy seed (``seeds`` of them) in the :mod:`schema` layout."""
    frames = []
    for s in range(seeds):
        g = seeding.rng(seed, "fake-episodes", s)
        act = g.choice(np.array(ACTIVITIES), size=n)
        lo = np.array([_RANGES_M[a][0] for a in act])
        hi = np.array([_RANGES_M[a][1] for a in act])
        d0 = g.uniform(hi + 0.5, 6.0)
        ok = g.random(n) < 0.85
        d1 = np.where(ok, g.uniform(lo + 0.2 * (hi - lo), hi), g.uniform(0.1, 6.0, n))
        steps = np.maximum(1, np.round((d0 - d1) / 0.4)).astype(int) + g.integers(0, 3, n)
        reasons = np.where(ok, "success", g.choice(np.array(["too_far", "too_close",
                                                             "out_of_view", "behind", "timeout"]), n))
        df = pd.DataFrame({
            "episode": np.arange(n), "seed": s, "activity": act,
            "start_d_m": d0, "start_alpha_rad": g.uniform(-1, 1, n),
            "start_rs_x": d0, "start_rs_y": -0.2, "start_ls_x": d0, "start_ls_y": 0.2,
            "p1_actions": ["F" * int(k) for k in steps], "p1_steps": steps,
            "p1_end_reason": reasons, "p1_success": ok, "p1_distance_m": d1,
            "p1_disengagement": g.uniform(0, 1, n), "p1_A": g.uniform(0.5, 0.95, n),
        })
        dis_near = g.uniform(0.1, 0.6, n)
        choices = {"Random": g.integers(0, 4, n), "0": np.zeros(n, int), "1": np.ones(n, int),
                   "2": np.full(n, 2), "3": np.full(n, 3),
                   "Lookup": np.where(np.isin(act, ["Iron", "Coffee"]), 2, 1),
                   "Lookup+d": np.where(np.isin(act, ["Iron", "Coffee"]), 2, np.where(d1 - 0.3 > lo, 1, 0)),
                   "P2": np.where(d1 - 0.3 > lo + 0.1, 1, 0),
                   "P2 sampled": np.where(d1 - 0.3 > lo + 0.2, 1, 0),
                   "Bayes": np.where(d1 - 0.6 > lo + 0.05, 2, np.where(d1 - 0.3 > lo, 1, 0)),
                   "Oracle": np.where(d1 - 0.6 > lo, 2, np.where(d1 - 0.3 > lo, 1, 0))}
        df["handover_predicted"] = pd.Series(act).where(ok)
        for method, a in choices.items():
            dist = d1 - np.take(_STEP_M, a)
            good = ok & (dist >= lo)
            dis = np.where(a > 0, dis_near, df["p1_disengagement"].to_numpy())
            A = df["p1_A"].to_numpy() * (1 - np.maximum(dist, 0) / 10)
            reward = np.where(good, -(1 - A) * dis, SimConfig(r2_form="literal").last_step_failure_reward)
            cols = {"action": a, "end_reason": np.where(good, "success", "too_close"),
                    "success": good, "distance_m": dist, "disengagement": dis, "A": A,
                    "reward": reward}
            for field, v in cols.items():
                v = pd.Series(v)
                df[ls(method, field)] = v.where(ok) if field != "success" else v & ok
            df[ls(method, "action")] = df[ls(method, "action")].astype("Int64")
        dist_final = np.where(ok, df[ls("P2", "distance_m")], d1)
        # crude path: evenly spaced positions from start to the final stop
        positions = [np.linspace(d0[i], dist_final[i], steps[i] + int(ok[i])) for i in range(n)]
        for z, (zlo, zhi) in ZONES_M.items():
            df[f"steps_{z}"] = [int(((p >= zlo) & (p < zhi)).sum()) for p in positions]
        df["path_length_m"] = np.abs(d0 - dist_final)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)

