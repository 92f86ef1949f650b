"""Write reports/: every table as CSV and JSON, the per-episode CSV, figures, report.md/.html."""

from __future__ import annotations

import importlib.metadata
import json
import math
import platform
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from approach_rl import __version__, atomic, stages
from approach_rl.config import to_dict
from approach_rl.evaluate import figures, paper, tables
from approach_rl.evaluate.config import EvaluateConfig
from approach_rl.evaluate.markdown import md_table, number, percent, with_interval
from approach_rl.evaluate.schema import BASELINES, LOOKUP_BAND_M
from approach_rl.evaluate.stage import (
    episodes_csv,
    figures_dir,
    headline_json,
    report_md,
    tables_dir,
)
from approach_rl.paths import Paths
from approach_rl.sim.config import SimConfig
from approach_rl.synth import stage as synth_stage


@dataclass
class Report:
    """What :func:`write_report` wrote, and the headline numbers."""

    headline: dict[str, Any]
    files: list[Path] = field(default_factory=list)


def _t4(built: dict[str, Any], row: str, col: str) -> float:
    """One cell of our Table 4."""
    t4 = built["table4"]
    return float(t4.loc[t4["last_step"].astype(str) == row, col].iloc[0])


PAPER_COLUMNS = ("Each `paper` column is the paper's value of the column before it, and `diff` ours "
                 "minus it.")


def build_tables(episodes: pd.DataFrame, level: float,
                 ranges_m: dict[str, tuple[float, float]] | None = None) -> dict[str, pd.DataFrame]:
    return {
        "table3": tables.table3(episodes, level, ranges_m),
        "table4": tables.table4(episodes, level),
        "fig4": tables.fig4(episodes, level),
        "proxemics": tables.proxemics(episodes, level),
        "end_reasons": tables.end_reasons(episodes, level),
    }


def _write_frame(df: pd.DataFrame, stem: Path) -> list[Path]:
    csv, js = stem.with_suffix(".csv"), stem.with_suffix(".json")
    with atomic.atomic_path(csv) as tmp:
        df.to_csv(tmp, index=False, float_format="%.6g")
    records = json.loads(df.to_json(orient="records", double_precision=10))
    atomic.write_json(js, records)
    return [csv, js]


def _clean(obj: Any) -> Any:
    if isinstance(obj, float) and math.isnan(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    return obj


def write_report(
    episodes: pd.DataFrame,
    *,
    cfg: EvaluateConfig,
    paths: Paths,
    trajectory_figure: Path | None = None,
    ranges_m: dict[str, tuple[float, float]] | None = None,
    p1_training: dict[str, Any] | None = None,
    readings: dict[str, pd.DataFrame] | None = None,
    recognizers: str | None = None,
    scripted_success: float | None = None,
    last_steps_m: tuple[float, ...] | None = None,
) -> Report:
    """All of reports/ that evaluate owns, from the per-episode table (``ranges_m``: each
    activity's stopping range, for Table 3's range column; ``readings``: ``r2_form`` -> the
    per-episode table of P2 trained under it, the default first; ``recognizers``: the line
    saying which recognizer fed each distance band, ``PredictionPools.bands``)."""
    level = cfg.confidence_level
    built = build_tables(episodes, level, ranges_m)
    files: list[Path] = []
    for name, df in built.items():
        files += _write_frame(df, tables_dir(paths) / name)
    with atomic.atomic_path(episodes_csv(paths)) as tmp:
        episodes.to_csv(tmp, index=False, float_format="%.6g")
    files.append(episodes_csv(paths))
    head = _clean(tables.headline(episodes, level, p1_training, scripted_success))
    atomic.write_json(headline_json(paths), head)
    files.append(headline_json(paths))

    figs: dict[str, Path] = {}
    if "fig4" in cfg.figures:
        figs["fig4"] = figures.plot_fig4(built["fig4"], figures_dir(paths) / "fig4.png", last_steps_m,
                                         reading=next(iter(readings or {}), None))
    if "table4" in cfg.figures:
        figs["table4"] = figures.plot_table4(built["table4"], episodes, figures_dir(paths) / "table4.png", level)
    if "proxemics" in cfg.figures:
        figs["proxemics"] = figures.plot_proxemics(built["proxemics"], figures_dir(paths) / "proxemics.png")
    if trajectory_figure is not None and "trajectories" in cfg.figures:
        figs["trajectories"] = trajectory_figure
    read: dict[str, pd.DataFrame] = {}
    if readings:
        read = tables.readings(readings, level)
        for name, df in read.items():
            files += _write_frame(df, tables_dir(paths) / "readings" / name)
        if "fig4" in cfg.figures:
            for form in list(readings)[1:]:  # the first is this run's default: Fig. 4 above
                figs[f"fig4_{form}"] = figures.plot_fig4(
                    read[f"fig4_{form}"], figures_dir(paths) / f"fig4_{form}.png", last_steps_m, reading=form)
    files += list(figs.values())

    text = render(built, head, cfg=cfg, paths=paths, figs=figs, readings=read, recognizers=recognizers)
    atomic.write_text(report_md(paths), text)
    files.append(report_md(paths))
    if cfg.html:
        files.append(_write_html(text, paths.reports / "report.html"))
    return Report(headline=head, files=files)


def _rel(path: Path, paths: Paths) -> str:
    try:
        return Path(path).resolve().relative_to(paths.reports.resolve()).as_posix()
    except ValueError:
        return Path(path).as_posix()


def _fmt(v: Any, digits: int = 2) -> str:
    return number(v, digits, blank="n/a")


def render(
    built: dict[str, pd.DataFrame],
    head: dict[str, Any],
    *,
    cfg: EvaluateConfig,
    paths: Paths,
    figs: dict[str, Path],
    readings: dict[str, pd.DataFrame] | None = None,
    recognizers: str | None = None,
) -> str:
    """report.md: readable on its own."""
    pct = int(round(cfg.confidence_level * 100))
    _paper_t3 = paper.table_rows("table3")["All"]  # the paper's own figures beside its text's
    lines = [
        "# approach-rl evaluation report",
        "",
        f"A reproduction of {paper.citation()}. The policies' figures come from "
        f"{head['episodes']:,} test episodes (seed {cfg.seed}, disjoint from training), with a "
        f"{pct}% confidence interval in brackets where one is given (Wilson for rates, Student t "
        "for means; `seeds [...]` is the interval over policy seeds when there are several"
        + ("" if any(c.endswith("_seeds_lo") for c in built["table3"].columns) else
           ": here one trained policy each, so the intervals cover the test episodes only, not the "
           "spread between training seeds, which is wider; `approach-rl train-policy p2 --seeds "
           "K` then `evaluate`, or `approach-rl sweep --study paper-readings`, measures it")
        + "); P1's "
        "training count is over its training episodes, and the recognizers' accuracies are "
        "cross-validation means +- the standard deviation over folds. `paper` is the "
        "published figure and `diff` ours minus the paper's. Generated by approach-rl "
        f"{__version__}; the tables are also in `tables/` as CSV and JSON, one row per test "
        "episode in `tables/episodes.csv`."
        + (" The recordings are the generated demo data (`approach-rl synth`), not the paper's: "
           "the `paper` columns check the pipeline against the published figures, not its findings."
           if synth_stage.demo_data(paths) else ""),
        "",
        "## Headline",
        "",
        "| | ours | paper |",
        "|---|---|---|",
        f"| P1 success rate, test (%) | {percent(head['p1_success_rate_pct'])} | {_fmt(head['paper_p1_test_success_rate_pct'])} (Table 4, \"0\": P1 on its test episodes) |",
        f"| ... the scripted navigator on the same episodes (%) | {percent(head.get('scripted_p1_success_rate_pct'))} | - |",
        f"| P1 success rate over its training episodes, the paper's count (%) | {percent(head['p1_training_success_rate_pct'])} | {_fmt(head['paper_p1_training_success_rate_pct'])} (Table 3 and Sect. 4.2) |",
        f"| P1+P2 success rate, test (%) | {percent(head['p1p2_success_rate_pct'])} | {_fmt(head['paper_p1p2_test_success_rate_pct'])} (Table 4, P2); Table 3: {_fmt(head['paper_table3_p1p2_success_rate_pct'])} |",
        f"| P2 brings successful episodes closer by (m) | {_ci(head, 'p2_closer_m', 2)} | {_fmt(head['paper_p2_closer_m'])} (Sect. 4.5, \"see Table 3\"; its Table 3 gives {_fmt(_paper_t3['p1_success_distance_m'] - _paper_t3['p1p2_success_distance_m'])}) |",
        f"| Impact: successful episodes where P2 moved closer (%) | {percent(head['impact_pct'])} | {_fmt(head['paper_impact_pct'])} (Table 3; Sect. 4.3 defines it over successful episodes, not whether training or test ones) |",
        "",
        *([recognizers, ""] if recognizers else []),
        "How good is P2's last step? Mean reward on the same hand-overs, and the share of the "
        "gap between a simple rule and a ceiling that P2 closes (1 = as good as the ceiling), "
        f"with its {pct}% interval over the hand-overs (paired: every row steps from the same "
        "states; the rules as fitted on them):",
        "",
        "| | mean reward | P2 closes (greedy) | P2 closes (sampled) |",
        "|---|---|---|---|",
        f"| P2 (greedy / sampled) | {_fmt(head['p2_mean_reward'], 3)} / {_fmt(head['p2_sampled_mean_reward'], 3)} | | |",
        f"| best constant step ({head['best_constant_last_step']}) to Oracle | {_fmt(head['best_constant_mean_reward'], 3)} to {_fmt(head['oracle_mean_reward'], 3)} | {_ci(head, 'p2_share_best_constant_to_oracle')} | {_ci(head, 'p2_sampled_share_best_constant_to_oracle')} |",
        f"| Lookup to Bayes (the ceiling of P2's inputs) | {_fmt(head['lookup_mean_reward'], 3)} to {_fmt(head['bayes_mean_reward'], 3)} | {_ci(head, 'p2_share_lookup_to_bayes')} | {_ci(head, 'p2_sampled_share_lookup_to_bayes')} |",
        f"| Lookup+d (per activity and {LOOKUP_BAND_M:g} m band, the strongest simple rule) to Bayes | {_fmt(head.get('lookup_distance_mean_reward'), 3)} to {_fmt(head['bayes_mean_reward'], 3)} | {_ci(head, 'p2_share_lookup_distance_to_bayes')} | {_ci(head, 'p2_sampled_share_lookup_distance_to_bayes')} |",
        f"| Random to Oracle (flatters: a random step often fails) | {_fmt(head['random_mean_reward'], 3)} to {_fmt(head['oracle_mean_reward'], 3)} | {_ci(head, 'p2_share_random_to_oracle')} | {_ci(head, 'p2_sampled_share_random_to_oracle')} |",
        "",
        "The Bayes rule closes " + _fmt(head['bayes_share_best_constant_to_oracle'], 3) + " of "
        "the best-constant-to-Oracle gap: what a perfect learner with P2's inputs could reach."
        + (" Here it equals the Oracle: no probability vector of the prediction cache is in two "
           "activities' pools, so P2's inputs name the activity, and a learner reaches this "
           "ceiling only by telling every vector of the cache apart. The Lookup (one step per "
           "predicted activity) is the simplest rule that reads the probabilities, Lookup+d "
           "(one per predicted activity and distance band) the simplest that reads both of "
           "P2's inputs."
           if head.get("bayes_mean_reward") == head.get("oracle_mean_reward") else ""),
        "",
        "## Table 3: P1 alone against P1+P2",
        "",
        "Success rate and mean final distance over all episodes; success distance over the "
        "successful ones. P1+P2 is P1 followed by P2's last step on the same episodes (where P1 "
        "failed, P2 never ran and P1's end stands). Impact: share of P1+P2's successful episodes "
        "in which P2 stepped forward (a last step above 0.0 m). The paper's Table 3 ties its P1 "
        "success rate to its 180,000 training episodes (Sect. 4.2: \"the number of episodes "
        "concluded successfully over the total amount executed\"); which episodes its other "
        "columns count it does not say, and its P1+P2 success rate above its P1's cannot come "
        "from the same episodes (P2 never runs where P1 failed). Ours are all the test "
        "episodes, so its values stand beside ours with no `diff`. The headline sets our training count beside "
        f"the paper's {_fmt(head['paper_p1_training_success_rate_pct'])}% and our test rates beside "
        f"its Table 4 ({_fmt(head['paper_p1_test_success_rate_pct'])}% for P1, "
        f"{_fmt(head['paper_p1p2_test_success_rate_pct'])}% for P1+P2). Each `paper` column is the "
        "paper's value of the column before it.",
        "",
        md_table(built["table3"]),
        "",
        "## Table 4: last-step methods",
        "",
        "Each method takes the last step from the same hand-over states (the episodes where P1 "
        "succeeded, `handovers`). Mean distance, disengagement and reward over those hand-overs; "
        "`success_rate_pct` over all test episodes, like the paper's (whose `0` row equals P1's "
        "success rate); `last_step_success_rate_pct` over the hand-overs, its `paper` column "
        "derived, not printed by the paper: its row over its row `0`. `share_*`: the part of the "
        "reward gap from Random, or from the best constant step, to the Oracle that the row "
        "closes. The paper's row `0` ends at a mean "
        f"{_fmt(_t4(built, '0', 'paper_mean_distance_m'))} m, not at its Table 3's P1 "
        "success distance, so compare each row's distance with row `0`'s rather than with the "
        "paper's: ours P2 "
        f"{_fmt(_t4(built, '0', 'mean_distance_m') - _t4(built, 'P2', 'mean_distance_m'))} m closer "
        "than `0`, the paper's "
        f"{_fmt(_t4(built, '0', 'paper_mean_distance_m') - _t4(built, 'P2', 'paper_mean_distance_m'))} m. "
        + PAPER_COLUMNS + " The rows the paper does not have:",
        "",
        *[f"- `{m}`: {text}" for m, text in BASELINES.items() if m != "Random"],
        "",
        md_table(built["table4"]),
        "",
        *([f"![Table 4 as a trade-off]({_rel(figs['table4'], paths)})", "",
           "The same rows as a picture: left is closer than always staying, up is a less distracted "
           "user; the paper's rows hollow, their distances also from the paper's row `0`.", ""]
          if "table4" in figs else []),
        "## Fig. 4: P2's choices per activity",
        "",
        "Over P1+P2's successful episodes: how often P2 chose each last step, the mean final "
        "distance (with standard deviation) and the mean prediction probability A(t) of Eq. 7. "
        "The paper published Fig. 4 as bar charts only, so there is no `paper` column.",
        "",
    ]
    if "fig4" in figs:
        lines += [f"![Fig. 4]({_rel(figs['fig4'], paths)})", ""]
    lines += [md_table(built["fig4"]), ""]
    lines += ["## Fig. 3: example trajectories", ""]
    if "trajectories" in figs:
        lines += [f"![example trajectories]({_rel(figs['trajectories'], paths)})", ""]
    else:
        lines += ["(not drawn in this run)", ""]
    lines += [
        "## Proxemics",
        "",
        "Where the robot stood after each action of P1+P2, in Hall's zones (intimate < 0.45 m, "
        "personal 0.45-1.2 m, social 1.2-3.6 m, public beyond): the mean per-episode share of "
        "steps; path length (metres travelled forward, P2's step included); steps to stop "
        "(actions, P2's decision included).",
        "",
    ]
    if "proxemics" in figs:
        lines += [f"![proxemics]({_rel(figs['proxemics'], paths)})", ""]
    lines += [md_table(built["proxemics"]), "", "## End reasons", "",
              md_table(built["end_reasons"]), ""]
    if readings:
        lines += _readings(readings, figs, paths)
    lines += _other_stages(paths, cfg)
    lines += _configuration(cfg, paths)
    return "\n".join(lines) + "\n"


def _readings(read: dict[str, pd.DataFrame], figs: dict[str, Path], paths: Paths) -> list[str]:
    forms = [c for c in read["summary"].columns if c not in ("figure", "paper")]
    lines = [
        "## Readings: the two forms of P2's reward",
        "",
        "The paper's text asks P2 to maximise \"the product between disengagement and "
        "prediction probability\" (Sect. 3.4.2); its Eq. 6, r2 = -(1 - A) x disengagement, "
        "is maximised by low disengagement. P2 was trained under each form (`r2_form`: "
        f"{' and '.join(f'`{f}`' for f in forms)}, the first being this run's default) after the "
        "same P1, on the same test episodes; rewards are each form's own, so compare the "
        "behaviour (distances, disengagement, choices) across forms and the rewards within one. "
        "The paper's Table 3 figures below are those of Table 3 above (its P1 rate over its training "
        "episodes; which episodes its other columns count the paper does not say).",
        "",
        md_table(read["summary"]),
        "",
        "### Table 3, P1+P2, under each form",
        "",
        md_table(read["table3"]),
        "",
        "### Table 4 under each form",
        "",
        md_table(read["table4"]),
        "",
    ]
    for form in forms[1:]:  # the default form's Fig. 4 is the report's own, above
        lines += [f"### Fig. 4 under `{form}`", ""]
        if f"fig4_{form}" in figs:
            lines += [f"![Fig. 4, {form}]({_rel(figs[f'fig4_{form}'], paths)})", ""]
        lines += [md_table(read[f"fig4_{form}"]), ""]
    study = paths.reports / "sweep" / "paper-readings" / "summary.md"
    where = ("[reports/sweep/paper-readings/summary.md](sweep/paper-readings/summary.md)" if study.is_file()
             else "reports/sweep/paper-readings/summary.md (not run in this folder yet)")  # no dead link
    lines += ["### More readings, and seeds", "",
              "Each form with other failure rewards, both start distributions and both view checks, "
              f"three policy seeds each: `approach-rl sweep --study paper-readings` writes {where}; "
              "its result on the demo data is in approach-rl's source tree, docs/study-paper-readings.md.", ""]
    return lines


def _torch_version() -> str:
    try:  # the installed version, without importing torch (a second) for a string
        return importlib.metadata.version("torch")
    except importlib.metadata.PackageNotFoundError:
        return "(not installed)"


def _ci(head: dict, key: str, digits: int = 3) -> str:
    """A headline figure with its interval (``key_lo`` / ``key_hi``) where it has one."""
    return with_interval(head.get(key), head.get(f"{key}_lo"), head.get(f"{key}_hi"), digits, blank="n/a")


def _other_stages(paths: Paths, cfg: EvaluateConfig) -> list[str]:
    lines = ["## Training curves and activity recognition", ""]
    found = False
    if "training_curves" in cfg.figures:
        for png in sorted((paths.reports / "policy").glob("*.png")):
            lines += [f"![{png.stem}]({_rel(png, paths)})", ""]
            found = True
    metrics = paths.reports / "ar" / "metrics.json"
    if metrics.exists():
        lines += _ar_table(metrics)
        found = True
    if "confusion" in cfg.figures:
        for png in sorted((paths.reports / "ar").glob("*confusion*.png")):
            lines += [f"![{png.stem}]({_rel(png, paths)})", ""]
            found = True
    if not found:
        lines += ["(train-ar and train-policy left no curves or matrices in reports/)", ""]
    return lines


def _ar_table(metrics: Path) -> list[str]:
    try:
        data = json.loads(metrics.read_text(encoding="utf-8"))
    except json.JSONDecodeError:
        return [f"({metrics}: not valid JSON)", ""]
    ref = paper.load()["text"]["ar_accuracy_pct"]
    lines = ["| recognizer | folds | accuracy (%) | macro F1 | windows | paper accuracy (%) |",
             "|---|---|---|---|---|---|"]
    for modality, kinds in data.items():
        if not isinstance(kinds, dict):
            continue
        for kind, m in kinds.items():
            if not isinstance(m, dict) or "accuracy_mean" not in m:
                continue
            acc, sd = m["accuracy_mean"], m.get("accuracy_std", float("nan"))
            scale = 100.0 if acc <= 1.0 else 1.0
            p = ref.get(modality, {})
            lines.append(
                f"| {modality} | {kind} | {acc * scale:.2f} +- {sd * scale:.2f} | "
                f"{_fmt(m.get('macro_f1'), 3)} | {m.get('n_windows', '')} | "
                f"{_fmt(p.get('mean'))} +- {_fmt(p.get('std'))} |"
            )
    return lines + ["", "+- is the standard deviation over folds. Random folds put overlapping windows "
                    "of one recording on both sides of a split, so they flatter; participant-grouped "
                    "folds are the honest figure. The paper's accuracies come from a fivefold "
                    "cross-validation of about 80,000 wearable and 60,000 camera instances (Sect. "
                    "3.3.1), which does not say how its folds were drawn: random folds are our reading.", ""]


def _configuration(cfg: EvaluateConfig, paths: Paths) -> list[str]:
    lock = stages.read_lock(paths)
    lock["evaluate"] = {"config": {"evaluate": to_dict(cfg)}}
    forms = {f: SimConfig(r2_form=f).last_step_failure_reward for f in ("product", "literal")}
    lines = ["## Configuration", "",
             "To reproduce: `approach-rl run` in this project folder (its `approach-rl.toml`, if "
             f"any, gave the settings below) with approach-rl {__version__}, Python "
             f"{platform.python_version()}, numpy {np.__version__} and torch {_torch_version()}: "
             "one seed gives the same numbers on one machine, slightly other ones on another CPU "
             "(README). `[sim] p2_failure_reward = null` is the form's default: "
             + ", ".join(f"{v:g} under `{f}`" for f, v in forms.items()) + ".", "",
             "The resolved config of every stage that produced these numbers (from "
             f"`{paths.lock}`):", ""]
    for name, entry in lock.items():
        lines += [f"<details><summary>{name}</summary>", "", "```json",
                  json.dumps(entry.get("config", {}), indent=2, sort_keys=True), "```", "",
                  "</details>", ""]
    return lines


def _write_html(text: str, target: Path) -> Path:
    from markdown_it import MarkdownIt  # ships with rich

    body = MarkdownIt("commonmark", {"html": True}).enable("table").render(text)
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>approach-rl report</title>"
        "<style>body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
        "table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;"
        "padding:2px 6px}img{max-width:100%}</style></head><body>" + body + "</body></html>\n"
    )
    return atomic.write_text(target, page)
