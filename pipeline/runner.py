"""The pipeline: the stage registry, and the one place a stage is checked, run or skipped.

:func:`run_stage` is every stage's way to run, alone (``approach-rl ingest``) or in
``approach-rl run``: it asks the stage for its spec, compares it with the lock, skips with
``<stage>: up to date (nothing changed)`` or executes the stage and records it. Stages only
declare and do (:class:`approach_rl.stages.Stage`). A changed ``[sim]`` value therefore
re-runs exactly the stages whose spec reads it.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

from approach_rl import (
    ACTIVITIES,
    ar,
    config,
    evaluate,
    ingest,
    paper_activities,
    policy,
    settings,
    stages,
    synth,
)
from approach_rl.console import console, info
from approach_rl.errors import ApproachRLError, InputError, MissingArtifactError
from approach_rl.evaluate.markdown import number, percent
from approach_rl.evaluate.stage import headline_json
from approach_rl.paths import Paths
from approach_rl.settings import Settings
from approach_rl.sim import derive
from approach_rl.synth.disengagement import DISTANCES_M as DEMO_DISTANCES_M
from rich.markup import escape
from rich.table import Table

STAGES: tuple[stages.Stage, ...] = (
    synth.STAGE,
    ingest.STAGE,
    ar.STAGE,
    derive.STAGE,
    policy.train_stage("p1"),
    policy.train_stage("p2"),
    policy.other_reading_stage(),
    evaluate.STAGE,
)
"""The pipeline in order."""


@dataclass
class StageOutcome:
    stage: str
    action: str
    """``ran``, ``up to date``, ``skipped`` or ``failed``."""
    reason: str
    seconds: float = 0.0
    result: Any = None
    """What the stage's ``execute`` returned (``None`` unless it ran)."""


def run_stage(stage: stages.Stage, cfg: Settings, *, paths: Paths = Paths(),
              force: bool = False) -> StageOutcome:
    """Run ``stage`` under ``cfg`` unless the lock says nothing changed (``force``: run anyway)."""
    t0 = time.perf_counter()
    with stages.folder_lock(paths):  # from the lock's check to its record: one writer at a time
        spec = stage.spec(cfg, paths)
        st = stages.status(stage.name, spec, paths)
        if st.up_to_date and not force:
            info(f"{stage.name}: up to date (nothing changed)")
            return StageOutcome(stage.name, "up to date", st.reason, time.perf_counter() - t0)
        result = stage.execute(cfg, paths)
        stages.record(stage.name, spec, paths)
    return StageOutcome(stage.name, "ran", "forced" if force else st.reason,
                        time.perf_counter() - t0, result)


# -- what would run ---------------------------------------------------------------------------


@dataclass
class StageState:
    """One row of ``approach-rl status``."""

    stage: stages.Stage
    up_to_date: bool
    reason: str
    skipped: bool = False


def status(cfg: Settings, *, paths: Paths = Paths()) -> list[StageState]:
    """Every stage, whether it is up to date, and what would re-run and why (runs nothing)."""
    out: list[StageState] = []
    stale_outputs: dict[str, str] = {}
    for stage in STAGES:
        why_not = stage.left_out(paths)
        if why_not:
            out.append(StageState(stage, True, f"skipped: {why_not}", skipped=True))
            continue
        try:
            spec = stage.spec(cfg, paths)
        except MissingArtifactError as exc:  # its inputs come from a stage that has not run
            out.append(StageState(stage, False, f"waits for an earlier stage: {exc}"))
            continue
        except InputError as exc:  # e.g. a malformed manifest: the stage would fail on it
            out.append(StageState(stage, False, f"would fail: {exc}"))
            continue
        st = stages.status(stage.name, spec, paths)
        reason = st.reason
        upstream = sorted({stale_outputs[k] for k in map(stages.key, spec.inputs)
                           if k in stale_outputs})
        if upstream and st.up_to_date:
            reason = f"will re-run if {', '.join(upstream)} changes its outputs"
        out.append(StageState(stage, st.up_to_date and not upstream, reason))
        if not st.up_to_date or upstream:
            for o in spec.outputs:
                stale_outputs[stages.key(o)] = stage.name
    return out


# -- run --------------------------------------------------------------------------------------


@dataclass
class RunResult:
    """What ``approach-rl run`` did, and evaluate's headline numbers."""

    outcomes: list[StageOutcome]
    headline: dict[str, Any] | None
    seconds: float

    @property
    def ran(self) -> list[str]:
        return [o.stage for o in self.outcomes if o.action == "ran"]


def run(cfg: Settings, *, paths: Paths = Paths(), force: bool = False,
        until: str | None = None, resume: bool = False) -> RunResult:
    """Every stage in order, each skipped when up to date; ``force`` re-runs them all.

    ``until`` stops after the named stage (``train-ar``, ...); ``resume`` continues an
    interrupted train-policy stage from its checkpoint (:func:`stages.resuming`).
    """
    settings.check_until(until, [s.name for s in STAGES])
    check_up_front(cfg, paths, until)
    with stages.folder_lock(paths):  # held throughout: a second run would see half our data
        _check_train_ar_if_due(cfg, paths, force, until)
        return _run(cfg, paths, force, until, resume)


def _check_train_ar_if_due(cfg: Settings, paths: Paths, force: bool, until: str | None) -> None:
    """``[ar]``'s device settings against this machine, checked before synth and ingest run when
    the run will reach a train-ar that is not up to date (the stage checks again itself)."""
    stage = next((s for s in STAGES if s.name == ar.STAGE.name), None)
    if stage is None or not reaches(until, stage.name):
        return
    if force or not stages.status(stage.name, stage.spec(cfg, paths), paths).up_to_date:
        from approach_rl.ar.train import check_machine  # torch: imported by the stage anyway

        check_machine(cfg.ar)


def check_up_front(cfg: Settings, paths: Paths, until: str | None) -> None:
    """What ``run`` and a sweep's driver (for each variant) check before any stage runs: the
    simulation's activities and the demo's folds. Not the machine: ``run`` checks that when
    train-ar is due, and a sweep's workers may have the GPU its driver lacks."""
    if reaches(until, "train-policy p1"):
        check_paper_activities(cfg)
    if reaches(until, ar.STAGE.name):
        check_demo_folds(cfg, paths)
    if reaches(until, derive.STAGE.name):
        check_recording_distances(cfg, paths)


def check_recording_distances(cfg: Settings, paths: Paths) -> None:
    """``[sim] near_recording_m`` / ``far_recording_m`` against the scores derive-ranges will
    read, before synth, ingest and train-ar run: the demo's, recorded at synth's fixed
    distances, or the user's ``disengagement.csv``, read in full (it is small)."""
    if synth.STAGE.left_out(paths):
        derive.read_scores(cfg, paths)
        return
    sim = cfg.sim
    if off := [d for d in DEMO_DISTANCES_M if not derive.near_a_recording(d, sim)]:
        # blame the one of the two that no longer holds the demo's near recording
        key = "near_recording_m" if DEMO_DISTANCES_M[0] in off else "far_recording_m"
        raise config.bad(f"sim.{key}", getattr(sim, key),
                         f"{' and '.join(f'{d:g}' for d in DEMO_DISTANCES_M)} m to hold the demo's "
                         f"recordings: with near_recording_m = {sim.near_recording_m:g} and far_recording_m = "
                         f"{sim.far_recording_m:g}, derive-ranges would refuse its disengagement.csv rows at "
                         f"{' and '.join(f'{d:g}' for d in off)} m; leave the two at their defaults for the demo")


def check_paper_activities(cfg: Settings) -> None:
    """The simulation models the paper's six activities (their stopping ranges, Tables 1-2):
    a run that will reach it with others is refused before ingest, not after train-ar."""
    if not paper_activities(cfg.ingest.activities):
        raise config.bad("ingest.activities", list(cfg.ingest.activities),
                         f"the paper's six ({', '.join(ACTIVITIES)}) for the simulation's stages; "
                         "`approach-rl run --until train-ar` trains recognizers of any activities")


def reaches(until: str | None, stage: str) -> bool:
    """Whether a run stopped after ``until`` (None: every stage) runs ``stage``."""
    names = [s.name for s in STAGES]
    return stage in names and (until is None or names.index(until) >= names.index(stage))


def check_demo_folds(cfg: Settings, paths: Paths) -> None:
    """Grouped folds the demo's participants cannot fill, refused before synth runs (else synth
    and ingest ran, then train-ar refused the folds). A sweep's driver checks it too; the
    machine checks it leaves to the workers, which may have the GPU it lacks."""
    if (not synth.STAGE.left_out(paths) and "grouped" in cfg.ar.split_kinds
            and cfg.synth.participants < cfg.ar.folds):
        raise config.bad("synth.participants", cfg.synth.participants,
                         f"at least [ar] folds = {cfg.ar.folds}: each grouped fold tests its own "
                         "participants; raise participants or lower folds")


def _run(cfg: Settings, paths: Paths, force: bool, until: str | None, resume: bool) -> RunResult:
    outcomes: list[StageOutcome] = []
    t_start = time.perf_counter()
    for stage in STAGES:
        why_not = stage.left_out(paths)
        if why_not:
            outcomes.append(StageOutcome(stage.name, "skipped", why_not))
        else:
            console.rule(f"[bold]{stage.name}")
            t0 = time.perf_counter()
            try:
                outcomes.append(run_stage(stages.resuming(stage) if resume else stage, cfg,
                                          paths=paths, force=force))
            except ApproachRLError as exc:
                outcomes.append(StageOutcome(stage.name, "failed", str(exc), time.perf_counter() - t0))
                _summary(outcomes, None, time.perf_counter() - t_start, paths)
                raise
        if stage.name == until:  # a stage left out still ends the run it is the last of
            break
    # up to date or just written alike: the headline is the file evaluate keeps it in
    head = headline_json(paths)
    headline = (json.loads(head.read_text(encoding="utf-8"))
                if evaluate.STAGE.name in (o.stage for o in outcomes) else None)
    res = RunResult(outcomes, headline, time.perf_counter() - t_start)
    _summary(res.outcomes, res.headline, res.seconds, paths)
    return res


def _summary(outcomes: list[StageOutcome], headline: dict[str, Any] | None, seconds: float,
             paths: Paths) -> None:
    table = Table(title="approach-rl run", title_justify="left")
    for col in ("stage", "what happened", "why", "seconds"):
        table.add_column(col, justify="right" if col == "seconds" else "left")
    style = {"ran": "green", "up to date": "dim", "skipped": "dim", "failed": "bold red"}
    for o in outcomes:
        table.add_row(o.stage, f"[{style[o.action]}]{o.action}[/]", escape(o.reason), f"{o.seconds:.1f}")
    console.print(table)
    if headline:
        h = Table(title="headline (ours vs the paper)", title_justify="left")
        for col in ("", "ours", "paper"):
            h.add_column(col, justify="left" if not col else "right")
        n = lambda key, d: number(headline.get(key), d, blank="n/a")  # noqa: E731
        # the paper's test-set figures (its Table 4); Table 3's 82.11 / 82.46 are in the report
        h.add_row("P1 success rate, test (%)", percent(headline.get("p1_success_rate_pct")),
                  n("paper_p1_test_success_rate_pct", 2))
        h.add_row("  scripted navigator, same episodes (%)", percent(headline.get("scripted_p1_success_rate_pct")), "")
        h.add_row("P1+P2 success rate, test (%)", percent(headline.get("p1p2_success_rate_pct")),
                  n("paper_p1p2_test_success_rate_pct", 2))
        h.add_row("P2 closer on success (m)", n("p2_closer_m", 2), n("paper_p2_closer_m", 2))
        h.add_row("Impact (%)", percent(headline.get("impact_pct")), n("paper_impact_pct", 2))
        h.add_row("P2 share, best constant step to oracle", n("p2_share_best_constant_to_oracle", 3), "")
        h.add_row("P2 share, lookup to Bayes rule", n("p2_share_lookup_to_bayes", 3), "")
        console.print(h)
    failed = [o.stage for o in outcomes if o.action == "failed"]
    if failed:
        info(f"Stopped at {failed[0]} after {seconds:.1f} s (the error follows).")
    elif outcomes and all(o.action in ("up to date", "skipped") for o in outcomes):
        info(f"Nothing to do: every stage is up to date ({seconds:.1f} s).")
    elif headline is not None:
        info(f"Done in {seconds:.1f} s; the report is {paths.reports / 'report.md'}.")
    else:
        info(f"Done in {seconds:.1f} s (stopped before evaluate).")


__all__ = ["STAGES", "RunResult", "StageOutcome", "StageState", "run", "run_stage", "status"]
