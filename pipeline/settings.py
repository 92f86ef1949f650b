"""The whole configuration: every table of approach-rl.toml as one typed object, resolved once.

Defaults <- the TOML file <- overrides (``run --quick``'s :data:`QUICK`, a subcommand's flags).
The runner hands the resolved :class:`Settings` to every stage, which reads its own table and
any neighbour's from it (train-policy reads ``[sim]``); no stage reads the file.
"""

from __future__ import annotations

import dataclasses
import os
import re
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from approach_rl import ACTIVITIES, config
from approach_rl.ar.config import ArConfig
from approach_rl.ar.data import reading
from approach_rl.errors import ConfigError, InputError
from approach_rl.evaluate.config import EvaluateConfig
from approach_rl.ingest.config import IngestConfig
from approach_rl.policy.config import PoliciesConfig
from approach_rl.sim.config import SimConfig
from approach_rl.sim.core import OBS_DIM
from approach_rl.sim.user_model import UserModel
from approach_rl.synth.config import SynthConfig


@dataclass(frozen=True)
class Settings:
    """One field per table of approach-rl.toml, in pipeline order."""

    synth: SynthConfig = field(default_factory=SynthConfig)
    ingest: IngestConfig = field(default_factory=IngestConfig)
    ar: ArConfig = field(default_factory=ArConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    policy: PoliciesConfig = field(default_factory=PoliciesConfig)
    evaluate: EvaluateConfig = field(default_factory=EvaluateConfig)


QUICK: dict[str, dict[str, Any]] = {
    # 2 min at a 0.15 clip share: 18 s camera clips, 5 100-frame windows each (0.25's 30 s
    # clips made each quick run 5-6 s slower, 30-33 s against 24-28 s, and the suite makes 6)
    "synth": {"participants": 4, "minutes": 2.0, "camera_clip_fraction": 0.15},
    "ar": {"epochs_max": 2, "patience_epochs": 1, "folds": 2, "split_kinds": ["grouped"],
           "batch_size": 128},
    # small batches and a higher rate: 32 quick updates bring P1 near 100% success (measured over
    # seeds 0-1), so P2's hand-overs (P1 must succeed first) stay cheap to generate
    "policy": {
        "p1": {"episodes": 8192, "episodes_per_update": 256, "lr": 0.01,
               "epsilon_decay_episodes": 2048, "test_episodes": 1000, "stop_min_episodes": 0,
               "checkpoint_every_updates": 0},
        "p2": {"episodes": 8192, "episodes_per_update": 1024, "lr": 0.01,
               "epsilon_decay_episodes": 2048, "test_episodes": 1000, "stop_min_episodes": 0,
               "checkpoint_every_updates": 0},
    },
    "evaluate": {"episodes": 1000, "batch_episodes": 1000},
}
"""``run --quick``: tiny data, few epochs and episodes, the same code paths. Applied over the
user's TOML and checked like it: a key no config has is an error."""


def check_file_grid_address(address: Any, where: str) -> None:
    """``[ar] grid_address`` as a config file (or a sweep, whose variants are config files) may
    set it: "" or "auto". This process unpickles what the cluster's tasks return, so a file,
    perhaps someone else's, must not choose a remote cluster."""
    if address not in (None, "", "auto"):
        raise ConfigError(f"{where}: [ar] grid_address: expected \"\" or \"auto\" in a config file, got "
                          f"{config.show(address)}; name a remote Ray cluster on the command line (train-ar "
                          "--address HOST:PORT), or with grid_address = \"auto\" in the environment "
                          "(RAY_ADDRESS=HOST:PORT, which Ray reads first)")


def check_until(until: str | None, names: list[str]) -> None:
    """``--until``: one of the stage ``names`` (a setting: exit 2 like every other)."""
    if until is not None and until not in names:
        raise ConfigError(f"--until: expected one of {', '.join(names)}, got {until!r}")


def load(config_file: str | Path | None = None, *, quick: bool = False, origin: str = "command line",
         **tables: Mapping[str, Any]) -> Settings:
    """Defaults <- ``config_file`` (``./approach-rl.toml`` if present) <- :data:`QUICK` when
    ``quick`` <- ``tables`` (``ingest={"camera_stride_frames": 10}``; ``None`` values, flags
    not given, are left out). An error in ``tables`` names ``origin`` as where it came from."""
    file_doc = config.load_toml(config_file)
    address = file_doc.get("ar", {}).get("grid_address") if isinstance(file_doc.get("ar"), Mapping) else None
    check_file_grid_address(address, str(config_file or config.DEFAULT_CONFIG_FILE))
    flags = _merge({}, tables)
    layers = [(origin, flags), ("run --quick", QUICK if quick else {}),
              (str(config_file or config.DEFAULT_CONFIG_FILE), file_doc)]
    doc = _merge(_merge(file_doc, QUICK if quick else {}), flags)
    known = [f.name for f in dataclasses.fields(Settings)]
    extra = sorted(set(doc) - set(known))
    if extra:
        message = config.unknown("table", extra, known)
        for name in extra:
            homes = _homes(name) if not isinstance(doc[name], Mapping) else []
            if homes:
                message += f"; {name} is a key of {', '.join(homes)}: put it under one of them"
        raise ConfigError(f"{_origin(extra[0], layers)}: {message}")
    try:
        cfg = config.build(Settings, doc)
        check(cfg)
    except ConfigError as exc:
        key = getattr(exc, "key", "")
        where = _origin(key, layers)
        err = ConfigError(f"{where}: {exc}")
        if where == origin and flags:
            # a flag set it: the CLI names the flag it was given as (cli/_common.friendly_errors)
            err.origin, err.value = origin, _value_at(flags, key)  # type: ignore[attr-defined]
        raise err from None
    return cfg


def check(cfg: Settings) -> None:
    """What no single table can check: settings that fit together and in memory. ``load`` runs
    it, so ``status`` and every command refuse such settings before any stage runs."""
    sim = cfg.sim
    for m in cfg.ar.modalities:
        try:
            reading(m, cfg.ar.steps(m))
        except ValueError as exc:
            raise config.keyed(ConfigError(f"[ar] {exc}"), f"ar.{m}_steps") from None
    names = [a.lower() for a in cfg.ingest.activities]
    if sorted(names) == sorted(a.lower() for a in ACTIVITIES) and names != [a.lower() for a in ACTIVITIES]:
        # the label is the position: reordered, one activity's windows would train and feed
        # another's stopping range in the simulation
        raise config.bad("ingest.activities", list(cfg.ingest.activities),
                         f"the paper's six in its order ({', '.join(ACTIVITIES)}): the simulation reads "
                         "the labels by position")
    if unknown_acts := [a for a in sim.user_model if a not in ACTIVITIES]:
        raise config.keyed(ConfigError(f"[sim.user_model]: {config.unknown('activity', unknown_acts, list(ACTIVITIES))}"),
                           f"sim.user_model.{unknown_acts[0]}")
    try:
        stop = UserModel.paper().with_overrides(sim.user_model).table("stopping_range_m")
    except InputError as exc:
        raise config.keyed(ConfigError(str(exc)), "sim.user_model") from None
    farthest, rule = ((sim.room_radius_m, "room_radius_m") if sim.start == "room" else
                      (stop[:, 1].max() + sim.start_gap_m[1], "the largest stopping-range edge + start_gap_m[1]"))
    if sim.too_far_m <= farthest:  # the world checks this too, but only when a stage builds it
        raise config.bad("sim.too_far_m", sim.too_far_m, f"more than the farthest start, {farthest:.2f} m ({rule})")
    if max(sim.last_steps_m) > stop[:, 1].max():
        raise config.bad("sim.last_steps_m", list(sim.last_steps_m), f"steps of at most {stop[:, 1].max()} m "
                         "(the farthest stopping-range edge: a longer last step always passes the user)")
    h, obs = sim.max_steps, OBS_DIM * 4
    p1, p2 = cfg.policy.p1, cfg.policy.p2
    # (key, what one batch holds at least, in bytes, how that was counted): the arrays
    # sim.rollout.play and the collectors allocate (a traced step is obs + action, distance,
    # reward; an untraced one action and distance)
    needs = [
        ("policy.p1.episodes_per_update", p1.episodes_per_update * h * (obs + 24),
         f"{p1.episodes_per_update:,} episodes x {h} steps x {obs + 24} bytes"),
        ("policy.p2.episodes_per_update", p2.episodes_per_update * (h * 16 + p2.samples_per_state * (obs + 16)),
         f"{p2.episodes_per_update:,} hand-overs x ({h} steps x 16 + {p2.samples_per_state} samples x {obs + 16}) bytes"),
        *[(f"policy.{w}.test_episodes", c.test_episodes * h * 16, f"{c.test_episodes:,} episodes x {h} steps x 16 bytes")
          for w, c in (("p1", p1), ("p2", p2))],
        ("evaluate.batch_episodes", (n := min(cfg.evaluate.batch_episodes, cfg.evaluate.episodes)) * h * 16,
         f"{n:,} episodes x {h} steps x 16 bytes"),
    ]
    limit = _memory_bytes()
    for key, need, how in needs:
        if limit is not None and need > limit:
            table, _, name = key.rpartition(".")
            raise config.keyed(ConfigError(
                f"[{table}] {name} = {_lookup(cfg, key)}: one batch needs at least {_gib(need)} ({how}), "
                f"more than the {_gib(limit)} of memory available: lower it, or [sim] max_steps = "
                f"{h:,}, the steps every episode holds room for"), key)


def _lookup(cfg: Any, key: str) -> Any:
    for part in key.split("."):
        cfg = getattr(cfg, part)
    return cfg


def _gib(n: float) -> str:
    return f"{n / 2**40:.1f} TiB" if n >= 2**40 else f"{n / 2**30:.1f} GiB"


def _memory_bytes() -> int | None:
    """Memory available now (Linux: MemAvailable), else the machine's; None where unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        return None


def _homes(name: str, cls: type = Settings, where: str = "") -> list[str]:
    """The tables with a key ``name`` (``[ar]``, ``[policy.p1]``, ...)."""
    out = []
    for f, tp in typing.get_type_hints(cls).items():
        if dataclasses.is_dataclass(tp):
            sub = f"{where}.{f}" if where else f
            out += [f"[{sub}]"] * (name in {x.name for x in dataclasses.fields(tp)}) + _homes(name, tp, sub)
    return out


def _value_at(layer: Any, key: str) -> Any:
    """The value a layer (a TOML document, the flags) gives dotted ``key``, or None."""
    for part in re.sub(r"\[\d+\]", "", key).split(".") if key else []:
        layer = layer.get(part) if isinstance(layer, Mapping) else None
    return layer if key and layer not in (None, {}) else None


def _origin(key: str, layers: list[tuple[str, Mapping[str, Any]]]) -> str:
    """Who set ``key`` (``policy.p1.seed``, ``sim.start_gap_m[1]``): the flag, ``--quick`` or
    the file that won the merge; a whole table's error is laid at the file's door first."""
    hits = [(label, v) for label, layer in layers if (v := _value_at(layer, key)) is not None]
    if not hits:
        return layers[-1][0]
    return hits[-1][0] if isinstance(hits[0][1], Mapping) else hits[0][0]


def _merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in top.items():
        if isinstance(v, Mapping):
            below = out.get(k)
            out[k] = _merge(below if isinstance(below, Mapping) else {}, v)
        elif v is not None:
            out[k] = v
    return out
