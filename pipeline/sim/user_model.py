"""The user model: per activity, the disengagement threshold and near/far ranges (Table 1) and
the stopping range (Table 2)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from approach_rl import ACTIVITIES, PAPER_CITATION, atomic
from approach_rl.errors import InputError


@dataclass(frozen=True)
class ActivityModel:
    """One activity's row of Tables 1 and 2."""

    threshold_m: float
    """Below this distance disengagement comes from ``near``, else from ``far``."""
    near: tuple[float, float]
    """(min, max) disengagement in [0, 1] at the near recording distance."""
    far: tuple[float, float]
    """(min, max) disengagement in [0, 1] at the far recording distance."""
    stopping_range_m: tuple[float, float]
    """(min, max) distance at which the robot may stop."""


@dataclass(frozen=True)
class UserModel:
    """Per-activity user model, in the order of ``approach_rl.ACTIVITIES``."""

    activities: dict[str, ActivityModel]
    source: str = "paper"
    """``paper`` or the CSV the ranges were derived from."""
    citation: str = PAPER_CITATION
    extra: dict[str, Any] = field(default_factory=dict)
    """Anything else stored in the JSON (e.g. the config that produced it)."""

    @classmethod
    def paper(cls) -> UserModel:
        """Tables 1 and 2 of the paper, shipped in ``approach_rl/data/paper_user_model.json``."""
        text = resources.files("approach_rl.data").joinpath("paper_user_model.json").read_text()
        return cls.from_dict(json.loads(text), where="paper_user_model.json")

    @classmethod
    def load(cls, path: str | Path) -> UserModel:
        path = Path(path)
        if not path.exists():
            raise InputError(f"{path}: user model not found (write one with `approach-rl derive-ranges`)")
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise InputError(f"{path}:{exc.lineno}: expected JSON, got {exc.msg}") from None
        except UnicodeDecodeError as exc:
            raise InputError(f"{path}: expected UTF-8 JSON, got byte {exc.object[exc.start]:#04x} "
                             f"at offset {exc.start}") from None
        return cls.from_dict(doc, where=str(path))

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], *, where: str = "user model") -> UserModel:
        acts = doc.get("activities") if isinstance(doc, Mapping) else None
        if not isinstance(acts, Mapping):
            raise InputError(f"{where}: expected an 'activities' table, got {type(acts).__name__}")
        missing = [a for a in ACTIVITIES if a not in acts]
        unknown = [a for a in acts if a not in ACTIVITIES]
        if missing or unknown:
            raise InputError(
                f"{where}: expected activities {', '.join(ACTIVITIES)}, "
                f"got missing {missing or 'none'}, unknown {unknown or 'none'}"
            )
        models = {a: _activity(acts[a], f"{where}: activities.{a}") for a in ACTIVITIES}
        extra = {k: v for k, v in doc.items() if k not in ("activities", "source", "citation")}
        return cls(models, str(doc.get("source", "paper")), str(doc.get("citation", PAPER_CITATION)), extra)

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "citation": self.citation,
            **self.extra,
            "activities": {
                a: {
                    "threshold_m": m.threshold_m,
                    "near": list(m.near),
                    "far": list(m.far),
                    "stopping_range_m": list(m.stopping_range_m),
                }
                for a, m in self.activities.items()
            },
        }

    def save(self, path: str | Path) -> Path:
        return atomic.write_json(path, self.to_dict())

    def with_overrides(self, overrides: Mapping[str, Any]) -> UserModel:
        """A copy with ``[sim.user_model.<activity>]`` edits applied (unset keys unchanged)."""
        if not overrides:
            return self
        acts = dict(self.activities)
        for name, ov in overrides.items():
            if name not in acts:
                raise InputError(
                    f"[sim.user_model]: expected an activity in {', '.join(ACTIVITIES)}, got {name!r}"
                )
            changes = {k: getattr(ov, k) for k in ("threshold_m", "near", "far", "stopping_range_m")}
            changes = {k: v for k, v in changes.items() if v is not None}
            merged = replace(acts[name], **changes)
            acts[name] = _activity(_model_dict(merged), f"[sim.user_model.{name}]")
        return replace(self, activities=acts)

    def table(self, name: str) -> np.ndarray:
        """One column as an array over activities: (6,) for threshold_m, (6, 2) for ranges."""
        return np.array([getattr(self.activities[a], name) for a in ACTIVITIES], dtype=np.float64)


def resolve(user_model: UserModel | str | Path | None, overrides: Mapping[str, Any] | None = None) -> UserModel:
    """A :class:`UserModel` from an object, a JSON path or ``None`` (the paper's tables)."""
    if user_model is None:
        model = UserModel.paper()
    elif isinstance(user_model, UserModel):
        model = user_model
    else:
        model = UserModel.load(user_model)
    return model.with_overrides(overrides or {})


def _model_dict(m: ActivityModel) -> dict[str, Any]:
    return {"threshold_m": m.threshold_m, "near": m.near, "far": m.far, "stopping_range_m": m.stopping_range_m}


def _pair(value: Any, where: str, lo: float, hi: float | None) -> tuple[float, float]:
    ok = (
        isinstance(value, (list, tuple))
        and len(value) == 2
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    )
    if ok:
        a, b = float(value[0]), float(value[1])
        ok = lo <= a <= b and (hi is None or b <= hi)
    if not ok:
        bound = f"{lo} <= min <= max" + (f" <= {hi}" if hi is not None else "")
        raise InputError(f"{where}: expected [min, max] with {bound}, got {value!r}")
    return a, b


def _activity(value: Any, where: str) -> ActivityModel:
    if not isinstance(value, Mapping):
        raise InputError(f"{where}: expected a table, got {value!r}")
    thr = value.get("threshold_m")
    if not isinstance(thr, (int, float)) or isinstance(thr, bool) or thr < 0:
        raise InputError(f"{where}.threshold_m: expected a distance >= 0, got {thr!r}")
    stop = _pair(value.get("stopping_range_m"), f"{where}.stopping_range_m", 0.0, None)
    if stop[0] >= stop[1]:
        raise InputError(f"{where}.stopping_range_m: expected min < max, got {list(stop)}")
    return ActivityModel(
        threshold_m=float(thr),
        near=_pair(value.get("near"), f"{where}.near", 0.0, 1.0),
        far=_pair(value.get("far"), f"{where}.far", 0.0, 1.0),
        stopping_range_m=stop,
    )
