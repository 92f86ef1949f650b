from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from _fake_episodes import fake_episodes
from approach_rl import ACTIVITIES, PAPER_CITATION, stats
from approach_rl.evaluate import paper, tables
from approach_rl.evaluate.schema import last_step_methods, ls, required_columns

# The module-scoped fixture below is built once only if every test here runs on one
# xdist worker (make test uses --dist loadgroup).
pytestmark = pytest.mark.xdist_group("test_evaluate_tables")


@pytest.fixture(scope="module")
def episodes() -> pd.DataFrame:
    return fake_episodes(400, seed=3)


def test_paper_numbers_carry_the_package_citation():
    assert paper.citation() == PAPER_CITATION
    t3 = paper.table_rows("table3")
    assert list(t3) == ["All", *ACTIVITIES]
    assert t3["All"]["p1_success_rate_pct"] == 82.11
    assert t3["PC"]["impact_pct"] == 69.37
    assert list(paper.table_rows("table4")) == ["Random", "0", "1", "2", "3", "P2"]
    assert paper.load()["text"]["test_episodes"] == 9000


def test_t_quantile_matches_tables():
    assert stats.t_quantile(0.95, 10) == pytest.approx(2.228139, abs=1e-5)
    assert stats.t_quantile(0.95, 1) == pytest.approx(12.7062, abs=1e-3)
    assert stats.t_quantile(0.99, 30) == pytest.approx(2.749996, abs=1e-5)
    assert stats.t_quantile(0.95, 5000) == pytest.approx(1.959964, abs=1e-5)


def test_wilson_interval():
    lo, hi = stats.wilson(82, 100)
    assert lo == pytest.approx(0.7333, abs=1e-4) and hi == pytest.approx(0.8830, abs=1e-4)
    assert stats.wilson(0, 10)[0] == pytest.approx(0.0, abs=1e-12)
    assert stats.wilson(10, 10)[1] == pytest.approx(1.0)
    assert all(math.isnan(v) for v in stats.wilson(0, 0))


def test_mean_ci_needs_two_values():
    m, lo, hi = stats.mean_ci(np.array([1.0, 2.0, 3.0]))
    assert m == 2.0 and lo == pytest.approx(2 - 4.302653 / math.sqrt(3), abs=1e-5)
    assert math.isnan(stats.mean_ci(np.array([1.0]))[1])


def test_fake_episodes_follow_the_schema(episodes):
    assert set(required_columns()) <= set(episodes.columns)


def test_table3_rows_columns_and_paper(episodes):
    t = tables.table3(episodes)
    assert list(t.columns[:2]) == ["activity", "episodes"]
    assert list(t["activity"]) == ["All", *ACTIVITIES]
    ref = paper.table_rows("table3")
    for m in tables.TABLE3_METRICS:
        for col in (m.name, f"{m.name}_lo", f"{m.name}_hi", f"paper_{m.name}"):
            assert col in t.columns
        assert list(t[f"paper_{m.name}"]) == [ref[a][m.name] for a in t["activity"]]
        # the paper's training episodes against our test episodes: no diff in any column
        assert f"diff_{m.name}" not in t.columns
        assert (t[f"{m.name}_lo"] <= t[m.name] + 1e-12).all()
        assert (t[m.name] <= t[f"{m.name}_hi"] + 1e-12).all()
    all_row = t.iloc[0]
    assert all_row["episodes"] == len(episodes)
    assert all_row["p1_success_rate_pct"] == pytest.approx(100 * episodes["p1_success"].mean())


def test_table3_definitions_by_hand():
    df = fake_episodes(50, seed=1)
    ok = df["p1_success"].to_numpy() & df[ls("P2", "success")].to_numpy(bool)
    final = np.where(df["p1_success"], df[ls("P2", "distance_m")], df["p1_distance_m"])
    t = tables.table3(df).set_index("activity").loc["All"]
    assert t["p1p2_success_rate_pct"] == pytest.approx(100 * ok.mean())
    assert t["p1p2_mean_distance_m"] == pytest.approx(final.mean())
    assert t["p1p2_success_distance_m"] == pytest.approx(final[ok].mean())
    moved = df[ls("P2", "action")].to_numpy(float)[ok] > 0
    assert t["impact_pct"] == pytest.approx(100 * moved.mean())
    pc = (df["activity"] == "PC").to_numpy()
    row = tables.table3(df).set_index("activity").loc["PC"]
    assert row["episodes"] == pc.sum() and row["p1p2_success_rate_pct"] == pytest.approx(100 * ok[pc].mean())
    assert row["p1p2_success_distance_m"] == pytest.approx(final[ok & pc].mean())
    h = tables.headline(df)
    assert h["p2_closer_m"] == pytest.approx((df["p1_distance_m"].to_numpy() - final)[ok].mean())
    assert h["p2_closer_m"] > 0  # the fake P2 steps 0.3 m where it can
    t4 = tables.table4(df).set_index("last_step")
    # Table 4's success rate is over every episode (a failed P1 counts), as the paper's: its
    # "0" row is P1's success rate; the per-hand-over rate is its own column
    handed = df["p1_success"].to_numpy(bool)
    assert t4.loc["0", "success_rate_pct"] == pytest.approx(100 * handed.mean())
    three = df[ls("3", "success")].to_numpy(bool)
    assert t4.loc["3", "success_rate_pct"] == pytest.approx(100 * (handed & three).mean())
    assert t4.loc["3", "last_step_success_rate_pct"] == pytest.approx(100 * three[handed].mean())
    assert t4.loc["0", "last_step_success_rate_pct"] == pytest.approx(100.0)
    assert t4.loc["3", "last_step_success_rate_pct"] < 100.0


def test_table4_rows_in_paper_order(episodes):
    t = tables.table4(episodes)
    assert list(t["last_step"]) == last_step_methods(4)
    assert t.columns[0] == "last_step"
    for col in ("mean_distance_m", "mean_disengagement", "success_rate_pct", "mean_reward",
                "paper_success_rate_pct", "diff_mean_distance_m"):
        assert col in t.columns
    assert "paper_mean_reward" not in t.columns  # the paper has no such column
    t = t.set_index("last_step")
    assert math.isnan(t.loc["Oracle", "paper_success_rate_pct"])
    assert t.loc["0", "paper_success_rate_pct"] == 84.19
    handed = episodes["p1_success"].to_numpy()
    assert t.loc["3", "mean_distance_m"] == pytest.approx(
        episodes[ls("3", "distance_m")][handed].mean())


def test_several_seeds_add_an_over_seeds_interval():
    t = tables.table3(fake_episodes(100, seeds=3))
    assert {"p1_success_rate_pct_seeds_lo", "p1_success_rate_pct_seeds_hi"} <= set(t.columns)
    assert (t["p1_success_rate_pct_seeds_hi"] <= 100).all()
    assert "p1_success_rate_pct_seeds_lo" not in tables.table3(fake_episodes(100)).columns


def test_fig4_proxemics_and_end_reasons(episodes):
    f = tables.fig4(episodes)
    assert list(f.columns[:2]) == ["activity", "action"]
    assert len(f) == 4 * (1 + len(ACTIVITIES))
    for _, g in f.groupby("activity"):
        assert g["freq_pct"].sum() == pytest.approx(100.0)
    p = tables.proxemics(episodes)
    shares = p[[f"share_{z}_pct" for z in ("intimate", "personal", "social", "public")]]
    assert np.allclose(shares.sum(axis=1), 100.0)
    assert {"path_length_m", "steps_to_stop"} <= set(p.columns)
    e = tables.end_reasons(episodes)
    assert set(e["system"]) == {"P1", "P1+P2"}
    reasons = [f"{r}_pct" for r in tables.END_REASONS]
    assert np.allclose(e[reasons].sum(axis=1), 100.0)


def test_headline(episodes):
    h = tables.headline(episodes)
    # no paper_X whose X means something else: Table 3's 82.11 counts training episodes
    assert h["paper_table3_p1_success_rate_pct"] == 82.11 == h["paper_p1_training_success_rate_pct"]
    assert "paper_p1_success_rate_pct" not in h and "paper_p1p2_success_rate_pct" not in h
    # the paper's test-set figures (Table 4, "0" and P2) beside its Table 3 / training ones
    assert h["paper_p1_test_success_rate_pct"] == 84.19 and h["paper_p1p2_test_success_rate_pct"] == 77.41
    assert h["scripted_p1_success_rate_pct"] is None
    assert tables.headline(episodes, scripted_success=0.5)["scripted_p1_success_rate_pct"] == 50.0
    assert h["oracle_mean_reward"] >= h["random_mean_reward"]
    assert 0 <= h["handovers"] <= h["episodes"] == len(episodes)


def test_headline_shares_measure_p2_against_the_strongest_baselines(episodes):
    t4 = tables.table4(episodes).set_index("last_step")
    r = t4["mean_reward"]
    h = tables.headline(episodes, p1_training={"success_rate": 0.9})
    best = max("0123", key=lambda j: r[j])
    assert h["best_constant_last_step"] == best
    assert h["p2_share_best_constant_to_oracle"] == pytest.approx(
        (r["P2"] - r[best]) / (r["Oracle"] - r[best]))
    assert h["p2_share_lookup_to_bayes"] == pytest.approx(
        (r["P2"] - r["Lookup"]) / (r["Bayes"] - r["Lookup"]))
    assert h["p2_share_random_to_oracle"] == pytest.approx(t4.loc["P2", "share_random_to_oracle"])
    assert h["p2_sampled_share_random_to_oracle"] == pytest.approx(t4.loc["P2 sampled", "share_random_to_oracle"])
    assert t4.loc["Oracle", "share_best_constant_to_oracle"] == pytest.approx(1.0)
    assert t4.loc[best, "share_best_constant_to_oracle"] == pytest.approx(0.0)
    assert h["p1_training_success_rate_pct"] == pytest.approx(90.0)
    # the paper's implied per-hand-over success: its row over its row 0
    assert t4.loc["3", "paper_last_step_success_rate_pct"] == pytest.approx(100 * 58.04 / 84.19)


def test_lookup_takes_the_best_constant_step_per_predicted_activity(episodes):
    from approach_rl.evaluate.rollout import _with_lookup

    df = episodes.drop(columns=[c for c in episodes if c.startswith("ls_lookup_")]).copy()
    # in the fake table step 0 is best everywhere; make step 2 best where Iron is predicted and
    # step 1 where Phone is, so the lookup has to tell the activities apart
    for act, step in (("Iron", "2"), ("Phone", "1")):
        df.loc[df["handover_predicted"] == act, ls(step, "reward")] = 1.0  # above any r2
    df = _with_lookup(df, 4)
    handed = df["p1_success"].to_numpy(bool)
    for act, g in df[handed].groupby("handover_predicted"):
        means = [g[ls(str(j), "reward")].mean() for j in range(4)]
        chosen = g[ls("Lookup", "action")].unique()
        assert list(chosen) == [int(np.argmax(means))], act
        assert g[ls("Lookup", "reward")].mean() == pytest.approx(max(means))
    by_act = df[handed].groupby("handover_predicted")[ls("Lookup", "action")].first()
    assert by_act["Iron"] == 2 and by_act["Phone"] == 1 and by_act["PC"] == 0
    assert df.loc[~handed, ls("Lookup", "action")].isna().all()
    r = tables.table4(df).set_index("last_step")["mean_reward"]
    assert r["Lookup"] > max(r[j] for j in "0123")


def test_the_best_constant_step_is_the_one_with_the_highest_mean_reward(episodes):
    df = episodes.copy()
    handed = df["p1_success"].to_numpy(bool)
    df.loc[handed, ls("2", "reward")] = 1.0  # step 2 now beats step 0, the fake table's best
    t4 = tables.table4(df).set_index("last_step")
    assert tables.best_constant(t4) == "2" and tables.headline(df)["best_constant_last_step"] == "2"


def test_lookup_by_distance_band_is_at_least_the_lookup_and_reads_the_distance(episodes):
    from approach_rl.evaluate.rollout import _with_lookup
    from approach_rl.evaluate.schema import LOOKUP_BAND_M

    df = episodes.drop(columns=[c for c in episodes if c.startswith("ls_lookup")]).copy()
    near = df["p1_distance_m"] < 1.2  # within one predicted activity, the best step depends on d
    df.loc[near & (df["handover_predicted"] == "TV"), ls("0", "reward")] = 1.0
    df.loc[~near & (df["handover_predicted"] == "TV"), ls("3", "reward")] = 1.0
    df = _with_lookup(df, 4)
    handed = df["p1_success"].to_numpy(bool)
    tv = handed & (df["handover_predicted"] == "TV").to_numpy()
    band = np.floor(df["p1_distance_m"] / LOOKUP_BAND_M)
    for _, g in df[tv].groupby(band[tv]):  # one step per band, the band's best
        assert g[ls("Lookup+d", "action")].nunique() == 1
    assert set(df.loc[tv & near, ls("Lookup+d", "action")]) == {0}
    assert set(df.loc[tv & ~near, ls("Lookup+d", "action")]) == {3}
    r = tables.table4(df).set_index("last_step")["mean_reward"]
    assert r["Lookup+d"] >= r["Lookup"]
    # the edited rewards put the table above the (unedited) Bayes rule: no gap, no share
    assert np.isnan(tables.headline(df)["p2_share_lookup_distance_to_bayes"])
    head = tables.headline(episodes)
    r = tables.table4(episodes).set_index("last_step")["mean_reward"]
    assert head["p2_share_lookup_distance_to_bayes"] == pytest.approx(
        (r["P2"] - r["Lookup+d"]) / (r["Bayes"] - r["Lookup+d"]))


def test_a_per_episode_table_from_before_lookup_d_still_makes_the_tables(episodes):
    # methods_in listed every method of today, so an older episodes.csv stopped on a KeyError
    old = episodes.drop(columns=[c for c in episodes if c.startswith("ls_lookup_d_")])
    t4 = tables.table4(old)
    assert "Lookup+d" not in set(t4["last_step"]) and "Lookup" in set(t4["last_step"])
    head = tables.headline(old)
    assert np.isnan(head["p2_share_lookup_distance_to_bayes"]) and np.isfinite(head["p2_share_lookup_to_bayes"])


def test_the_over_seeds_interval_is_the_t_interval_of_the_per_seed_rates():
    df = fake_episodes(300, seeds=3, seed=5)
    t = tables.table3(df).set_index("activity")
    per_seed = [100.0 * g["p1_success"].astype(bool).mean() for _, g in df.groupby("seed", sort=True)]
    assert len(set(per_seed)) > 1  # else a collapsed interval would pass too
    _, lo, hi = stats.mean_ci(np.asarray(per_seed), 0.95)
    assert t.loc["All", "p1_success_rate_pct_seeds_lo"] == pytest.approx(max(0.0, lo))
    assert t.loc["All", "p1_success_rate_pct_seeds_hi"] == pytest.approx(min(100.0, hi))
    assert t.loc["All", "p1_success_rate_pct_seeds_lo"] < t.loc["All", "p1_success_rate_pct_seeds_hi"]


def test_end_reasons_count_p2s_end_where_p1_handed_over(episodes):
    df = episodes.copy()
    handed = df["p1_success"].astype(bool).to_numpy()
    # some of P2's last steps fail, so P1+P2's row must differ from P1's and from step 0's
    fails = np.flatnonzero(handed)[::7]
    df.loc[df.index[fails], ls("P2", "end_reason")] = "too_close"
    df.loc[df.index[fails], ls("P2", "success")] = False
    e = tables.end_reasons(df).set_index(["system", "activity"])
    final = np.where(handed, df[ls("P2", "end_reason")].astype(object), df["p1_end_reason"].astype(object))
    for reason in tables.END_REASONS:
        assert e.loc[("P1+P2", "All"), f"{reason}_pct"] == pytest.approx(100.0 * (final == reason).mean()), reason
        assert e.loc[("P1", "All"), f"{reason}_pct"] == pytest.approx(
            100.0 * (df["p1_end_reason"] == reason).mean()), reason
    assert e.loc[("P1+P2", "All"), "too_close_pct"] > e.loc[("P1", "All"), "too_close_pct"]


def test_fig4_columns_by_hand(episodes):
    f = tables.fig4(episodes).set_index(["activity", "action"])
    ok = episodes[tables.final_success(episodes)]
    sub = ok[ok["activity"] == ACTIVITIES[0]]
    for a in range(4):
        pick = sub[sub[ls("P2", "action")] == a]
        if len(pick) < 3:
            continue
        row = f.loc[(ACTIVITIES[0], a)]
        assert row["mean_pred_prob"] == pytest.approx(pick[ls("P2", "A")].mean())
        assert row["sd_distance_m"] == pytest.approx(pick[ls("P2", "distance_m")].std(ddof=1))
        assert row["mean_distance_m"] == pytest.approx(pick[ls("P2", "distance_m")].mean())


def test_ratio_ci_is_the_share_of_paired_gaps_with_a_delta_method_interval():
    rng = np.random.default_rng(0)
    b = rng.uniform(0.5, 1.5, 4000)  # the gap from the low rule to the ceiling, per hand-over
    a = 0.8 * b + rng.normal(0.0, 0.2, b.size)  # the method's gain over the low rule
    r, lo, hi = stats.ratio_ci(a, b)
    assert r == pytest.approx(a.mean() / b.mean()) and lo < r < hi
    # the interval is the one of the mean of the linearised terms (a - r b) / mean(b)
    _, mlo, mhi = stats.mean_ci((a - r * b) / b.mean())
    assert hi - lo == pytest.approx(mhi - mlo)
    # a method that always closes the same share of each gap has no uncertainty left
    assert stats.ratio_ci(0.5 * b, b)[1:] == pytest.approx((0.5, 0.5))
    # and a quarter of the hand-overs gives about twice the width
    _, qlo, qhi = stats.ratio_ci(a[:1000], b[:1000])
    assert 1.6 < (qhi - qlo) / (hi - lo) < 2.4
    assert all(math.isnan(v) for v in stats.ratio_ci(a[:1], b[:1]))
    assert all(math.isnan(v) for v in stats.ratio_ci(a, -b))  # no gap to close


def test_headline_shares_carry_their_interval_over_the_handovers(episodes):
    h = tables.headline(episodes)
    shares = [k for k in h if "_share_" in k and not k.endswith(("_lo", "_hi"))]
    assert len(shares) == 9
    for k in shares:
        assert h[f"{k}_lo"] <= h[k] <= h[f"{k}_hi"], k
    assert h["p2_closer_m_lo"] <= h["p2_closer_m"] <= h["p2_closer_m_hi"]


def test_wilson_bounds_at_none_or_all_are_exactly_0_and_1():
    # 0 of 1,506 gave a lower bound of 2.2e-17: the report printed "0.0000 [0.0000, 0.2544]"
    for n in (1, 7, 1506, 9000):
        assert stats.wilson(0, n)[0] == 0.0 and stats.wilson(n, n)[1] == 1.0
    lo, hi = stats.wilson(3, 9000)
    assert 0.0 < lo < 3 / 9000 < hi
