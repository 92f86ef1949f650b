"""reports/sweep/NAME/summary.{csv,json,md}: one row per variant and seed, one per variant over
its seeds (mean and 95% Student t interval), and the trade-off figure."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any

from approach_rl import atomic
from approach_rl.evaluate.markdown import rate_digits
from approach_rl.evaluate.stage import headline_json, tables_dir
from approach_rl.paths import Paths
from approach_rl.stats import mean_ci

HEADLINE = ("p1_success_rate_pct", "p1_training_success_rate_pct", "p1p2_success_rate_pct",
            "impact_pct", "p2_closer_m", "p2_share_best_constant_to_oracle",
            "p2_share_lookup_to_bayes")
TABLE4 = (("p2_mean_distance_m", "mean_distance_m"), ("p2_mean_disengagement", "mean_disengagement"),
          ("p2_success_rate_pct", "success_rate_pct"))
"""(column, table4.csv column) of its P2 row: the trade-off P2 makes."""
METRICS = HEADLINE + tuple(c for c, _ in TABLE4)


def metrics(reports: Path) -> dict[str, float | None]:
    """A variant's headline metrics; ``None`` where it has none (stopped with --until, failed)."""
    out: dict[str, float | None] = dict.fromkeys(METRICS)
    try:
        paths = Paths(reports=reports)  # evaluate names its files (evaluate.stage)
        head = json.loads(headline_json(paths).read_text(encoding="utf-8"))
        out.update({k: head.get(k) for k in HEADLINE})
        with open(tables_dir(paths) / "table4.csv", encoding="utf-8", newline="") as f:
            p2 = next((r for r in csv.DictReader(f) if r["last_step"] == "P2"), {})
        out.update({c: float(p2[t]) if p2.get(t) not in (None, "") else None for c, t in TABLE4})
    except (OSError, ValueError):
        pass
    return out


def rows(planned: list, results: dict[str, dict[str, Any]], swept: list[str],
         out_dir: Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    per_seed, groups = [], {}
    for v, vdir, _ in planned:
        r = results.get(v.id, {})
        # only what this sweep's run of the variant evaluated: the folder may hold an earlier
        # run's report (other base settings, or this one stopped by --until or a failure)
        evaluated = not r.get("error") and "evaluate" in (
            *r.get("ran", ()), *r.get("linked", ()), *r.get("up_to_date", ()))
        row = {"variant": v.id, "seed": v.seed, **{k: v.overrides.get(k) for k in swept},
               "status": "failed" if r.get("error") else "ok" if evaluated else "not evaluated",
               **(metrics(vdir / "reports") if evaluated else dict.fromkeys(METRICS)),
               # a variant that failed or stopped early may hold an earlier run's report: none
               "report": os.path.relpath(vdir / "reports" / "report.md", out_dir) if evaluated else ""}
        per_seed.append(row)
        groups.setdefault(json.dumps([v.overrides.get(k) for k in swept]), []).append(row)
    agg = []
    for members in groups.values():
        failed = sum(m["status"] == "failed" for m in members)
        unevaluated = sum(m["status"] == "not evaluated" for m in members)
        # seeds: how many seeds the means are over (a failed or unevaluated seed has no metrics),
        # its own column: in one "seed" column a count read as a seed (df[df.seed == 1]);
        # <metric>_n: how many of them had that metric (evaluate leaves some out, e.g. P2's
        # distance gain when P2 never succeeds)
        row = {"variant": "mean over seeds", "seed": None, "seeds": len(members) - failed - unevaluated,
               **{k: members[0][k] for k in swept},
               "status": ", ".join([f"{failed} failed"] * bool(failed) + [f"{unevaluated} not evaluated"]
                                   * bool(unevaluated)) or "ok"}
        for m in METRICS:
            values = [x[m] if x[m] is not None else math.nan for x in members]
            mean, lo, hi = mean_ci(values, rate=m.endswith("_pct"))
            row |= {m: _clean(mean), f"{m}_lo": _clean(lo), f"{m}_hi": _clean(hi),
                    f"{m}_n": sum(math.isfinite(v) for v in values)}
        agg.append(row)
    return per_seed, agg


def _clean(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else x


def write(name: str, planned: list, results: dict[str, dict[str, Any]], swept: list[str],
          reports_root: Path, base: dict[str, Any] | None = None) -> list[Path]:
    """The summary files; ``base``: what every variant shares and the variant ids do not say
    (the base config file and its sha256, ``quick``, ``until``), recorded so a summary of a
    quick run or of another base config cannot pass for a full one."""
    base = base or {}
    out = Path(reports_root) / name
    per_seed, agg = rows(planned, results, swept, out)
    cols = list(dict.fromkeys(k for r in [*per_seed, *agg] for k in r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in [*per_seed, *agg]:
        w.writerow({k: _fmt(v) for k, v in r.items()})
    files = [atomic.write_text(out / "summary.csv", buf.getvalue()),
             atomic.write_json(out / "summary.json", {
                 "name": name, "swept": swept, "base": base,
                 "interval": "mean over seeds with its 95% Student t interval (df = n - 1); "
                             "none with fewer than 2 seeds; <metric>_n seeds had the metric",
                 "per_seed": per_seed, "aggregated": agg})]
    from . import figures

    # no variant evaluated (every one stopped by --until, or failed): no figure of nothing
    evaluated = any(r["status"] == "ok" for r in per_seed)
    draws = {"tradeoff": lambda t: figures.tradeoff(agg, t, swept)} if evaluated else {}
    if swept and evaluated:
        draws["effects"] = lambda t: figures.effects(per_seed, swept, t)
    for fig in ("tradeoff", "effects"):  # an earlier run's figure is not this one's, drawn or not
        (out / f"{fig}.png").unlink(missing_ok=True)
    drawn = []
    for fig, draw in draws.items():
        try:
            files.append(draw(out / f"{fig}.png"))
            drawn.append(fig)
        except Exception as exc:  # noqa: BLE001 - a figure must not lose the tables
            from approach_rl.console import warn

            warn(f"sweep {name}: no {fig} figure ({type(exc).__name__}: {exc})")
    # last, and showing only the figures drawn: an interrupt or a failed figure left it
    # pointing at PNGs that were not there
    files.append(atomic.write_text(out / "summary.md", markdown(name, swept, per_seed, agg, base, drawn)))
    return files


def _fmt(v: Any) -> Any:
    return "" if v is None else (f"{v:.6g}" if isinstance(v, float) else v)


SHOWN = (("P1 %", "p1_success_rate_pct", 1), ("P1+P2 %", "p1p2_success_rate_pct", 1),
         ("Impact %", "impact_pct", 1), ("P2 closer m", "p2_closer_m", 3),
         ("P2 distance m", "p2_mean_distance_m", 3), ("P2 diseng.", "p2_mean_disengagement", 3),
         ("share const->oracle", "p2_share_best_constant_to_oracle", 3),
         ("share lookup->Bayes", "p2_share_lookup_to_bayes", 3))


def markdown(name: str, swept: list[str], per_seed: list[dict], agg: list[dict],
             base: dict[str, Any], figures: list[str]) -> str:
    head = ["variant", *swept, "seed", "status", *(label for label, _, _ in SHOWN), "report"]
    made = (f"Base settings: {('`' + base['config_file'] + '`') if base.get('config_file') else 'the defaults'}"
            + (f" (sha256 {base['config_sha256'][:12]})" if base.get("config_sha256") else "")
            + ("; **quick** (tiny data, few epochs: not the full-size figures)" if base.get("quick") else "")
            + (f"; stopped after `{base['until']}`" if base.get("until") else "") + ".")
    lines = [f"# Sweep {name}", "", made, "", "## Per variant and seed", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in per_seed:
        cells = [f"`{r['variant']}`", *(str(r[k]) for k in swept), str(r["seed"]), r["status"],
                 *(_n(r[m], d, m) for _, m, d in SHOWN),
                 f"[report]({r['report']})" if r["report"] else ""]  # rows() links evaluated ones only
        lines.append("| " + " | ".join(cells) + " |")
    head = [*swept, "seeds", *(label for label, _, _ in SHOWN)]
    lines += ["", "## Over seeds (mean [95% CI])", "", "| " + " | ".join(head) + " |",
              "|" + "---|" * len(head)]
    for r in agg:
        cells = [*(str(r[k]) for k in swept), str(r["seeds"]) + ("" if r["status"] == "ok" else f" ({r['status']})"),
                 *(_n(r[m], d, m) + (f" [{_n(r[m + '_lo'], d, m)}, {_n(r[m + '_hi'], d, m)}]"
                                  if r.get(m + "_lo") is not None else "")
                   + (f" (n={r[m + '_n']})" if r[m] is not None and r[m + "_n"] != r["seeds"] else "")
                   for _, m, d in SHOWN)]
        lines.append("| " + " | ".join(cells) + " |")
    if any(r["status"] == "ok" for r in per_seed):
        for fig in figures:
            lines += ["", f"![{fig}]({fig}.png)"]
        lines.append("")
    else:
        lines += ["", "No variant reached evaluate in this run, so there are no numbers and no figures.", ""]
    return "\n".join(lines) + "\n"


def _n(v: Any, d: int, metric: str = "") -> str:
    """``v`` to ``d`` decimals; a rate (``_pct``) to as many more as it takes not to print
    99.95% as 100.0 (the report's rule)."""
    if v is None:
        return "n/a"
    return f"{v:.{rate_digits(v, d) if metric.endswith('_pct') else d}f}"
