"""``approach-rl derive-ranges``: disengagement scores -> ``data/processed/user_model.json``.

Sect. 3.1 / 3.3.3: scale each video's Affectiva disengagement (0-100) to [0, 1], group by
activity and recording distance (near / far), and keep each group's min and max. Thresholds
(Table 1) and stopping ranges (Table 2) are not in the data: they come from the paper, and
any ``[sim.user_model.<activity>]`` edit applies last. Without ``disengagement.csv`` the
paper's published ranges are written.
"""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from approach_rl import ACTIVITIES, config, stages
from approach_rl.console import info, warn
from approach_rl.errors import InputError, finite_number, reads_text
from approach_rl.paths import Paths, contained
from approach_rl.sim.config import SimConfig
from approach_rl.sim.user_model import UserModel

if TYPE_CHECKING:  # annotations only: settings imports this package
    from approach_rl.settings import Settings

HEADER = ("participant", "activity", "distance_m", "disengagement")
SCORE_MAX = 100.0
"""Affectiva disengagement is an integer 0..100 (Sect. 3.1)."""


def _stage_config(cfg: SimConfig) -> dict:
    """The part of [sim] the user model depends on (other sim values do not re-run it)."""
    full = config.to_dict(cfg)
    return {k: full[k] for k in ("near_recording_m", "far_recording_m", "user_model")}


def spec(settings: Settings, paths: Paths) -> stages.StageSpec:
    csv_path = paths.disengagement_csv
    return stages.StageSpec(
        config=_stage_config(settings.sim),
        inputs=[csv_path] if csv_path.exists() else [],
        outputs=[paths.user_model],
        table="sim",
    )


def execute(settings: Settings, paths: Paths) -> UserModel:
    """Write ``paths.user_model`` and return it."""
    cfg = settings.sim
    paper = UserModel.paper()
    csv_path = paths.disengagement_csv
    if (ranges := read_scores(settings, paths)) is not None:
        acts = {a: replace(paper.activities[a], near=ranges[a]["near"], far=ranges[a]["far"]) for a in ACTIVITIES}
        model = replace(paper, activities=acts, source=str(csv_path))
        where = f"ranges from {csv_path}, thresholds and stopping ranges from the paper"
    else:
        model = paper
        where = f"the paper's Tables 1-2: {csv_path} not found"
        if not paths.raw.exists() and paths.raw != Paths().raw:
            # a mistyped --raw-dir, most likely: the user model is replaced (a project with no
            # data/raw at all, using the paper's tables, is not warned)
            warn(f"derive-ranges: the raw folder {paths.raw} does not exist: writing the paper's ranges "
                 "in place of any derived from your scores (check --raw-dir)")
    model = replace(model.with_overrides(cfg.user_model), extra={"config": _stage_config(cfg)})
    model.save(paths.user_model)
    info(f"derive-ranges: wrote {paths.user_model} ({where})")
    return model


STAGE = stages.Stage("derive-ranges", spec, execute)


def read_scores(settings: Settings, paths: Paths) -> dict[str, dict[str, tuple[float, float]]] | None:
    """The ranges of ``paths.disengagement_csv`` (:func:`read_ranges`), None without the file;
    it must lie in the raw folder unless ``[ingest] allow_outside_raw``. ``run`` calls this
    before any stage runs too, so a bad row stops it before train-ar, not after."""
    csv_path = paths.disengagement_csv
    if not csv_path.exists():
        return None
    if not settings.ingest.allow_outside_raw:
        contained(str(csv_path), csv_path, paths.raw.resolve(), "the disengagement scores")
    return read_ranges(csv_path, settings.sim)


def recording_tolerance_m(cfg: SimConfig) -> float:
    """How far (m) a row's distance may lie from one of the two recording distances."""
    return RECORDING_TOLERANCE * (cfg.far_recording_m - cfg.near_recording_m)


def near_a_recording(distance_m: float, cfg: SimConfig) -> bool:
    """Whether ``distance_m`` is one of the two recordings' (within the tolerance)."""
    return min(abs(distance_m - cfg.near_recording_m),
               abs(distance_m - cfg.far_recording_m)) <= recording_tolerance_m(cfg)

RECORDING_TOLERANCE = 0.25
"""A row's distance may lie this fraction of the gap between the two recording distances from
one of them (0.25 m for the paper's 1.5 and 2.5 m): a tape-measured position, not a third
distance."""


@reads_text
def read_ranges(path: Path, cfg: SimConfig) -> dict[str, dict[str, tuple[float, float]]]:
    """Per activity, the (min, max) scaled disengagement of the near and far recordings."""
    split = 0.5 * (cfg.near_recording_m + cfg.far_recording_m)
    # the videos were shot at two fixed distances (Sect. 3.1): a row far from both is another
    # recording, or a unit slip, not a point to bin by the midpoint
    tol = recording_tolerance_m(cfg)
    groups: dict[tuple[str, str], list[float]] = {(a, g): [] for a in ACTIVITIES for g in ("near", "far")}
    with open(path, newline="", encoding="utf-8-sig") as f:  # -sig: Excel's BOM
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None or tuple(h.strip() for h in header) != HEADER:
            raise InputError(f"{path}:1: expected header {','.join(HEADER)}, got {','.join(header or [])!r}")
        for row in reader:
            line = reader.line_num
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != len(HEADER):
                raise InputError(f"{path}:{line}: expected {len(HEADER)} fields, got {len(row)}")
            _, activity, dist_s, score_s = (c.strip() for c in row)
            if activity not in ACTIVITIES:
                raise InputError(f"{path}:{line}: expected activity one of {', '.join(ACTIVITIES)}, got {activity!r}")
            dist = finite_number(f"{path}:{line}", "distance_m", dist_s)
            if dist <= 0:
                raise InputError(f"{path}:{line}: expected distance_m > 0, got {dist_s!r}")
            if not near_a_recording(dist, cfg):
                raise InputError(f"{path}:{line}: expected distance_m within {tol:g} m of [sim] "
                                 f"near_recording_m = {cfg.near_recording_m:g} or far_recording_m = "
                                 f"{cfg.far_recording_m:g} (the two recording distances), got {dist_s!r}: "
                                 "set those two to your recordings' distances")
            score = finite_number(f"{path}:{line}", "disengagement", score_s)
            if not 0.0 <= score <= SCORE_MAX:
                raise InputError(f"{path}:{line}: expected disengagement in 0-100, got {score_s!r}")
            groups[(activity, "near" if dist < split else "far")].append(score / SCORE_MAX)
    scores = [v for vs in groups.values() for v in vs]
    if scores and 0 < max(scores) <= 1.0 / SCORE_MAX:
        # every score at most 1 of 100: scores already scaled to 0-1 (as in Table 1) would
        # be divided by 100 again, and every range with them
        raise InputError(f"{path}: expected disengagement on Affectiva's 0-100 scale, got every score "
                         f"at most {max(scores) * SCORE_MAX:g}: scores already scaled to 0-1? multiply them by 100")
    empty = [f"{a} {g} ({cfg.near_recording_m if g == 'near' else cfg.far_recording_m} m)"
             for (a, g), v in groups.items() if not v]
    if empty:
        raise InputError(f"{path}: expected rows for every activity at both distances, got none for {', '.join(empty)}")
    return {a: {g: (min(groups[(a, g)]), max(groups[(a, g)])) for g in ("near", "far")} for a in ACTIVITIES}


