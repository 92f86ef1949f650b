"""Table 3, Table 4, Fig. 4 data, proxemics and end reasons, from the per-episode table.

Every builder takes the per-episode results (:mod:`approach_rl.evaluate.schema`) and returns a
DataFrame whose first column labels the row as the paper does. A metric ``x`` comes with its
confidence interval ``x_lo``/``x_hi`` from the episode counts (Wilson for rates, Student t for
means); when the episodes come from several policy seeds, ``x_seeds_lo``/``x_seeds_hi`` give the
t interval over the per-seed values. Where the paper published a number, ``paper_x`` and
``diff_x`` (ours minus the paper's) sit beside it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pandas as pd
from approach_rl import ACTIVITIES, stats
from approach_rl.evaluate import paper
from approach_rl.evaluate.schema import ZONES_M, constant_steps, ls, methods_in
from approach_rl.sim.core import END_REASONS as _CODES

END_REASONS: tuple[str, ...] = _CODES[1:]

Selector = Callable[[pd.DataFrame], np.ndarray]


@dataclass(frozen=True)
class Metric:
    """One table column: a rate (boolean values, shown in %) or a mean of float values."""

    name: str
    kind: Literal["rate", "mean"]
    values: Selector


# -- derived per-episode quantities ------------------------------------------------------------


def _bool(s: pd.Series) -> np.ndarray:
    return s.fillna(False).astype(bool).to_numpy()


def final_success(df: pd.DataFrame) -> np.ndarray:
    """P1+P2 succeeded: P1 reached the stopping range and P2's last step kept the episode good."""
    return _bool(df["p1_success"]) & _bool(df[ls("P2", "success")])


def final_distance(df: pd.DataFrame) -> np.ndarray:
    """Where P1+P2 stopped: after P2's last step, or where P1 failed (P2 never ran)."""
    p1 = df["p1_distance_m"].to_numpy(float)
    p2 = df[ls("P2", "distance_m")].to_numpy(float)
    return np.where(_bool(df["p1_success"]), p2, p1)


def final_end_reason(df: pd.DataFrame) -> np.ndarray:
    p2 = df[ls("P2", "end_reason")].astype(object).to_numpy()
    return np.where(_bool(df["p1_success"]), p2, df["p1_end_reason"].astype(object).to_numpy())


def steps_to_stop(df: pd.DataFrame) -> np.ndarray:
    """Actions until the robot stopped: P1's steps plus P2's decision when it got one."""
    return sum(df[f"steps_{z}"].to_numpy(float) for z in ZONES_M)


# -- generic table machinery -------------------------------------------------------------------


def _point(metric: Metric, df: pd.DataFrame) -> tuple[float, int]:
    v = np.asarray(metric.values(df))
    if metric.kind == "rate":
        v = v.astype(bool)
        return (100.0 * v.mean() if v.size else np.nan), int(v.size)
    v = v.astype(float)
    v = v[np.isfinite(v)]
    return (float(v.mean()) if v.size else np.nan), int(v.size)


def metric_cells(metric: Metric, df: pd.DataFrame, level: float) -> dict[str, float]:
    """``{name, name_lo, name_hi}`` (and the over-seeds interval when there are several seeds)."""
    v = np.asarray(metric.values(df))
    if metric.kind == "rate":
        v = v.astype(bool)
        k, n = int(v.sum()), int(v.size)
        lo, hi = stats.wilson(k, n, level)
        cells = {metric.name: 100.0 * k / n if n else np.nan, f"{metric.name}_lo": 100.0 * lo,
                 f"{metric.name}_hi": 100.0 * hi}
    else:
        mean, lo, hi = stats.mean_ci(v.astype(float), level)
        cells = {metric.name: mean, f"{metric.name}_lo": lo, f"{metric.name}_hi": hi}
    if "seed" in df.columns and df["seed"].nunique() > 1:
        per_seed = [_point(metric, g)[0] for _, g in df.groupby("seed", sort=True)]
        _, slo, shi = stats.mean_ci(np.asarray(per_seed), level, rate=metric.kind == "rate")
        cells[f"{metric.name}_seeds_lo"], cells[f"{metric.name}_seeds_hi"] = slo, shi
    return cells


def build_table(
    groups: list[tuple[str, pd.DataFrame]],
    metrics: list[Metric],
    *,
    label: str,
    level: float,
    paper_rows: dict[str, dict[str, Any]] | None = None,
    count_name: str = "episodes",
    diffs: bool = True,
) -> pd.DataFrame:
    """One row per ``(label, episodes)`` group; ``paper_`` columns where published, and
    ``diff_`` beside them when ``diffs`` (not where the paper counted other episodes)."""
    paper_rows = paper_rows or {}
    published = {k for row in paper_rows.values() for k, v in row.items() if v is not None}
    rows = []
    for name, sub in groups:
        row: dict[str, Any] = {label: name, count_name: len(sub)}
        for m in metrics:
            row.update(metric_cells(m, sub, level))
            if m.name in published:
                ref = paper_rows.get(name, {}).get(m.name)
                ref = np.nan if ref is None else float(ref)
                row[f"paper_{m.name}"] = ref
                if diffs:
                    row[f"diff_{m.name}"] = row[m.name] - ref
        rows.append(row)
    return pd.DataFrame(rows)


def activity_order(df: pd.DataFrame) -> list[str]:
    """The paper's activities in its order, then any others the user configured."""
    present = [a for a in df["activity"].astype(str).unique()]
    known = [a for a in ACTIVITIES if a in present]
    return known + sorted(set(present) - set(known))


def by_activity(df: pd.DataFrame, *, all_label: str = "All") -> list[tuple[str, pd.DataFrame]]:
    """``[("All", df), ("PC", ...), ...]``: the row order of the paper's Table 3."""
    acts = df["activity"].astype(str)
    return [(all_label, df)] + [(a, df[acts == a]) for a in activity_order(df)]


# -- the tables --------------------------------------------------------------------------------

TABLE3_METRICS: list[Metric] = [
    Metric("p1_success_rate_pct", "rate", lambda d: _bool(d["p1_success"])),
    Metric("p1_mean_distance_m", "mean", lambda d: d["p1_distance_m"].to_numpy(float)),
    Metric(
        "p1_success_distance_m",
        "mean",
        lambda d: d["p1_distance_m"].to_numpy(float)[_bool(d["p1_success"])],
    ),
    Metric("p1p2_success_rate_pct", "rate", final_success),
    Metric("p1p2_mean_distance_m", "mean", final_distance),
    Metric("p1p2_success_distance_m", "mean", lambda d: final_distance(d)[final_success(d)]),
    Metric(
        "impact_pct",
        "rate",
        lambda d: d[ls("P2", "action")].to_numpy(float)[final_success(d)] > 0,
    ),
]


def table3(df: pd.DataFrame, level: float = 0.95,
           ranges_m: dict[str, tuple[float, float]] | None = None) -> pd.DataFrame:
    """Table 3: P1 alone against P1+P2, for all episodes and per activity.

    ``ranges_m`` (activity -> stopping range) adds the paper's "Range (m)" column.
    """
    t = build_table(
        by_activity(df), TABLE3_METRICS, label="activity", level=level,
        # The paper's Table 3 counts its 180,000 training episodes (Sect. 4.2 says so of P1's
        # success rate; its distances and Impact are over "the episodes executed", the same ones
        # as far as the text tells), ours the test episodes: a difference would compare unlike things
        paper_rows=paper.table_rows("table3"), diffs=False,
    )
    if ranges_m:
        t.insert(1, "range_m", [f"{ranges_m[a][0]:g}-{ranges_m[a][1]:g}" if a in ranges_m else ""
                                for a in t["activity"]])
    return t


def _table4_metrics(method: str) -> list[Metric]:
    def handed(d: pd.DataFrame) -> np.ndarray:
        return _bool(d["p1_success"])

    def col(field: str) -> Selector:
        return lambda d: d[ls(method, field)].to_numpy(float)[handed(d)]

    return [
        Metric("mean_distance_m", "mean", col("distance_m")),
        Metric("mean_disengagement", "mean", col("disengagement")),
        # over every test episode, like the paper's (its "0" row, 84.19%, is P1's success rate)
        Metric("success_rate_pct", "rate", lambda d: handed(d) & _bool(d[ls(method, "success")])),
        Metric("last_step_success_rate_pct", "rate",
               lambda d: _bool(d[ls(method, "success")])[handed(d)]),
        Metric("mean_reward", "mean", col("reward")),
    ]


def _paper_table4() -> dict[str, dict[str, Any]]:
    """The paper's Table 4 with the per-hand-over success each row implies: its success rate
    over its row 0's, since always stepping 0 m fails only where P1 failed."""
    rows = paper.table_rows("table4")
    base = rows["0"]["success_rate_pct"]
    return {m: {**r, "last_step_success_rate_pct": 100.0 * r["success_rate_pct"] / base}
            for m, r in rows.items()}


def _share(r: pd.Series, method: str, low: str, high: str) -> float:
    """How much of the reward gap from method ``low`` to ``high`` ``method`` closes (nan where
    the table lacks one: a per-episode table written before the method existed)."""
    if not {method, low, high} <= set(r.index):
        return np.nan
    gap = r[high] - r[low]
    return float((r[method] - r[low]) / gap) if gap > 0 else np.nan


def best_constant(t4: pd.DataFrame) -> str:
    """The constant last step with the highest mean reward (Table 4 indexed by method)."""
    consts = [m for m in t4.index if str(m).isdigit()]
    return str(t4.loc[consts, "mean_reward"].astype(float).idxmax())


def table4(df: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Table 4: the last-step methods from the same hand-over states (P1's successes), each
    with the share of the reward gap it closes from Random and from the best constant step to
    the oracle."""
    handed = int(_bool(df["p1_success"]).sum())
    parts = []
    for method in methods_in(df):
        t = build_table([(method, df)], _table4_metrics(method), label="last_step", level=level,
                        paper_rows=_paper_table4())
        t.insert(2, "handovers", handed)
        parts.append(t)
    t4 = pd.concat(parts, ignore_index=True)
    r = t4.set_index("last_step")["mean_reward"]
    best = best_constant(t4.set_index("last_step"))
    t4["share_random_to_oracle"] = [_share(r, m, "Random", "Oracle") for m in r.index]
    t4["share_best_constant_to_oracle"] = [_share(r, m, best, "Oracle") for m in r.index]
    return t4


def fig4(df: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Fig. 4 data: per activity and P2 action, over P1+P2's successful episodes.

    ``freq_pct`` is the share of the activity's successful episodes in which P2 chose the action;
    ``mean_distance_m``/``sd_distance_m`` the final distance; ``mean_pred_prob`` the mean A(t)
    (the scaled prediction probability of Eq. 7) at the final state.
    """
    ok = df[final_success(df)]
    rows = []
    for name, sub in by_activity(ok):
        actions = sub[ls("P2", "action")].to_numpy(float)
        for a in range(constant_steps(df)):
            pick = sub[actions == a]
            k, n = len(pick), len(sub)
            lo, hi = stats.wilson(k, n, level)
            dist = pick[ls("P2", "distance_m")].to_numpy(float)
            mean, dlo, dhi = stats.mean_ci(dist, level)
            rows.append({
                "activity": name, "action": a, "successes": n, "episodes": k,
                "freq_pct": 100.0 * k / n if n else np.nan,
                "freq_pct_lo": 100.0 * lo, "freq_pct_hi": 100.0 * hi,
                "mean_distance_m": mean, "mean_distance_m_lo": dlo, "mean_distance_m_hi": dhi,
                "sd_distance_m": float(dist.std(ddof=1)) if dist.size > 1 else np.nan,
                "mean_pred_prob": float(pick[ls("P2", "A")].mean()) if k else np.nan,
            })
    return pd.DataFrame(rows)


def _zone_share(zone: str) -> Selector:
    def share(d: pd.DataFrame) -> np.ndarray:
        total = steps_to_stop(d)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(total > 0, 100.0 * d[f"steps_{zone}"].to_numpy(float) / total, np.nan)

    return share


PROXEMICS_METRICS: list[Metric] = [
    *(Metric(f"share_{z}_pct", "mean", _zone_share(z)) for z in ZONES_M),
    Metric("path_length_m", "mean", lambda d: d["path_length_m"].to_numpy(float)),
    Metric("steps_to_stop", "mean", steps_to_stop),
    Metric("final_distance_m", "mean", final_distance),
]


def proxemics(df: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Share of steps per proxemic zone (mean over episodes), path length, steps to stop."""
    return build_table(by_activity(df), PROXEMICS_METRICS, label="activity", level=level)


def end_reasons(df: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """How episodes ended, per activity, for P1 alone and for P1+P2."""
    parts = []
    for system, reasons in (("P1", lambda d: d["p1_end_reason"].astype(object).to_numpy()),
                            ("P1+P2", final_end_reason)):
        metrics = [Metric(f"{r}_pct", "rate", lambda d, r=r, f=reasons: f(d) == r)
                   for r in END_REASONS]
        t = build_table(by_activity(df), metrics, label="activity", level=level)
        t.insert(0, "system", system)
        parts.append(t)
    return pd.concat(parts, ignore_index=True)


def headline(df: pd.DataFrame, level: float = 0.95,
             p1_training: dict[str, Any] | None = None,
             scripted_success: float | None = None) -> dict[str, Any]:
    """The few numbers `approach-rl run` prints beside the paper's. P2's shares measure it
    against the strongest simple baselines and the ceiling of its inputs (docs/evaluation.md);
    ``p1_training``: P1's training record (its model's ``meta["test"]["training"]``);
    ``scripted_success``: the scripted navigator's success on the same test episodes, P1's
    simple baseline.

    The paper gives P1's success twice: 82.11% in Table 3, which its text calls the count
    over the 180,000 training episodes, and 84.19% as Table 4's "0" row (always stepping 0 m
    after P1) on its 9,000 test episodes; P1+P2 likewise 82.46% (Table 3) and 77.41% (Table 4,
    P2). Both are kept, the test-set figure beside our test rate."""
    t3 = table3(df, level).set_index("activity").loc["All"]
    t4 = table4(df, level).set_index("last_step")
    r = t4["mean_reward"]
    best = best_constant(t4)
    p1_ok = _bool(df["p1_success"])
    ref = paper.load()
    train = (p1_training or {}).get("success_rate")
    ok = final_success(df)  # P2's gain over P1 on each episode P1+P2 ended in success
    closer, *closer_ci = stats.mean_ci(df["p1_distance_m"].to_numpy(float)[ok] - final_distance(df)[ok], level)
    handed = df[p1_ok]
    # each share and its interval over the hand-overs (the rules as fitted on them, held fixed)
    shares = {key: (_share(r, *triple), _share_interval(handed, *triple, level))
              for key, triple in _shares(best).items()}
    head = {
        "episodes": len(df),
        "p1_success_rate_pct": float(t3["p1_success_rate_pct"]),
        "paper_table3_p1_success_rate_pct": ref["table3"]["rows"]["All"]["p1_success_rate_pct"],
        "paper_p1_test_success_rate_pct": ref["table4"]["rows"]["0"]["success_rate_pct"],
        "scripted_p1_success_rate_pct": None if scripted_success is None else 100.0 * scripted_success,
        "p1_training_success_rate_pct": None if train is None else 100.0 * train,
        "paper_p1_training_success_rate_pct": ref["text"]["p1_final_training_success_rate_pct"],
        "p1p2_success_rate_pct": float(t3["p1p2_success_rate_pct"]),
        "paper_table3_p1p2_success_rate_pct": ref["table3"]["rows"]["All"]["p1p2_success_rate_pct"],
        "paper_p1p2_test_success_rate_pct": ref["table4"]["rows"]["P2"]["success_rate_pct"],
        "p1_success_distance_m": float(t3["p1_success_distance_m"]),
        "p1p2_success_distance_m": float(t3["p1p2_success_distance_m"]),
        "p2_closer_m": closer,
        "paper_p2_closer_m": ref["text"]["p2_success_distance_improvement_m"],
        "impact_pct": float(t3["impact_pct"]),
        "paper_impact_pct": ref["table3"]["rows"]["All"]["impact_pct"],
        "p2_mean_reward": float(r["P2"]),
        "p2_sampled_mean_reward": float(r["P2 sampled"]),
        "random_mean_reward": float(r["Random"]),
        "best_constant_last_step": best,
        "best_constant_mean_reward": float(r[best]),
        "lookup_mean_reward": float(r["Lookup"]),
        "lookup_distance_mean_reward": float(r.get("Lookup+d", np.nan)),
        "bayes_mean_reward": float(r["Bayes"]),
        "oracle_mean_reward": float(r["Oracle"]),
        **{key: value for key, (value, _) in shares.items()},
        "handovers": int(p1_ok.sum()),
        "p2_closer_m_lo": closer_ci[0], "p2_closer_m_hi": closer_ci[1],
    }
    for key, (_, (lo, hi)) in shares.items():
        head[f"{key}_lo"], head[f"{key}_hi"] = lo, hi
    return head


def _shares(best: str) -> dict[str, tuple[str, str, str]]:
    """headline.json's shares: key -> (method, from, to)."""
    return {"p2_share_best_constant_to_oracle": ("P2", best, "Oracle"),
            "p2_share_lookup_to_bayes": ("P2", "Lookup", "Bayes"),
            "p2_sampled_share_best_constant_to_oracle": ("P2 sampled", best, "Oracle"),
            "p2_sampled_share_lookup_to_bayes": ("P2 sampled", "Lookup", "Bayes"),
            "p2_share_lookup_distance_to_bayes": ("P2", "Lookup+d", "Bayes"),
            "p2_sampled_share_lookup_distance_to_bayes": ("P2 sampled", "Lookup+d", "Bayes"),
            "bayes_share_best_constant_to_oracle": ("Bayes", best, "Oracle"),
            "p2_share_random_to_oracle": ("P2", "Random", "Oracle"),
            "p2_sampled_share_random_to_oracle": ("P2 sampled", "Random", "Oracle")}


def _share_interval(handed: pd.DataFrame, method: str, low: str, high: str, level: float) -> tuple[float, float]:
    """The interval of :func:`_share` over the hand-overs ``handed``: its rewards are paired
    (every method steps from the same states), so the ratio of mean gaps has a delta-method
    interval (``stats.ratio_ci``); nan where the table lacks a method."""
    cols = [ls(m, "reward") for m in (method, low, high)]
    if not set(cols) <= set(handed.columns):
        return np.nan, np.nan
    p, lo, hi = (handed[c].to_numpy(float) for c in cols)
    return stats.ratio_ci(p - lo, hi - lo, level)[1:]


READING_TABLE3 = ("p1p2_success_rate_pct", "p1p2_success_distance_m", "impact_pct")
READING_TABLE4 = ("mean_distance_m", "mean_disengagement", "success_rate_pct", "mean_reward",
                  "share_best_constant_to_oracle")


def side_by_side(built: dict[str, pd.DataFrame], label: str, columns: tuple[str, ...]) -> pd.DataFrame:
    """Several readings' copies of one table in one: for each column the paper's value (where
    published), then each reading's (``<reading>_<column>``)."""
    first = next(iter(built.values()))
    out = pd.DataFrame({label: first[label]})
    for c in columns:
        if f"paper_{c}" in first:
            out[f"paper_{c}"] = first[f"paper_{c}"]
        for name, t in built.items():
            out[f"{name}_{c}"] = t[c].to_numpy()
    return out


def readings(episodes: dict[str, pd.DataFrame], level: float = 0.95) -> dict[str, pd.DataFrame]:
    """Each reading of Eq. 6 (``r2_form`` -> its per-episode table) beside the others and the
    paper: ``summary`` (the figures the paper states), ``table3`` (P1+P2 columns), ``table4``,
    and each reading's ``fig4_<reading>``."""
    heads = {k: headline(df, level) for k, df in episodes.items()}
    t4 = {k: table4(df, level) for k, df in episodes.items()}
    f4 = {k: fig4(df, level) for k, df in episodes.items()}
    ref = next(iter(heads.values()))
    # each row its own figure and decimals: rates to 2 (the paper's precision, and one failure in
    # 9,000 shows), metres to 2, disengagement and shares to 3
    rows = [("P1+P2 success rate, test (%; paper: Table 4, P2)", "p1p2_success_rate_pct", "paper_p1p2_test_success_rate_pct", 2),
            ("Impact: successes where P2 moved closer (%)", "impact_pct", "paper_impact_pct", 2),
            ("P2 brings successes closer by (m)", "p2_closer_m", "paper_p2_closer_m", 2)]
    summary = [({"figure": text, "paper": ref[ref_key], **{k: h[key] for k, h in heads.items()}}, d)
               for text, key, ref_key, d in rows]
    summary.append(({"figure": "P2 mean disengagement (Table 4)", "paper": paper.table_rows("table4")["P2"]["mean_disengagement"],
                     **{k: float(t.set_index("last_step").loc["P2", "mean_disengagement"]) for k, t in t4.items()}}, 3))
    for a in range(constant_steps(next(iter(episodes.values())))):
        summary.append(({"figure": f"P2 chose last step {a} (% of successes)", "paper": np.nan,
                         **{k: float(f[(f["activity"] == "All") & (f["action"] == a)]["freq_pct"].iloc[0])
                            for k, f in f4.items()}}, 2))
    for text, key in (("P2's share of the gap from the best constant last step to the Oracle", "p2_share_best_constant_to_oracle"),
                      ("P2's share of the gap from the Lookup to the Bayes rule", "p2_share_lookup_to_bayes")):
        summary.append(({"figure": text, "paper": np.nan, **{k: h[key] for k, h in heads.items()}}, 3))
    summary_df = pd.DataFrame([row for row, _ in summary])
    summary_df.attrs["row_digits"] = [d for _, d in summary]
    out = {"summary": summary_df,
           "table3": side_by_side({k: table3(df, level) for k, df in episodes.items()},
                                  "activity", READING_TABLE3),
           "table4": side_by_side(t4, "last_step", READING_TABLE4)}
    return out | {f"fig4_{k}": f for k, f in f4.items()}
