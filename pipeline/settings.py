"""The whole configuration: every table of approach-rl.toml as one typed object, resolved once.

Defaults <- the TOML file <- overrides (``run --quick``'s :data:`QUICK`, a subcommand's flags).
The runner hands the resolved :class:`Settings` to every stage, which reads its own table and
any neighbour's from it (train-policy reads ``[sim]``); no stage reads the file.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from approach_rl import config
from approach_rl.ar.config import ArConfig
from approach_rl.errors import ConfigError
from approach_rl.evaluate.config import EvaluateConfig
from approach_rl.ingest.config import IngestConfig
from approach_rl.policy.config import PoliciesConfig
from approach_rl.sim.config import SimConfig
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
    # 2 min at a 0.25 clip share: 30 s camera clips, so every clip yields 100-frame windows
    "synth": {"participants": 4, "minutes": 2.0, "camera_clip_fraction": 0.25},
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


def load(config_file: str | Path | None = None, *, quick: bool = False,
         **tables: Mapping[str, Any]) -> Settings:
    """Defaults <- ``config_file`` (``./approach-rl.toml`` if present) <- :data:`QUICK` when
    ``quick`` <- ``tables`` (``ingest={"camera_stride_frames": 10}``; ``None`` values, flags
    not given, are left out)."""
    doc = config.load_toml(config_file)
    if quick:
        doc = _merge(doc, QUICK)
    doc = _merge(doc, tables)
    known = [f.name for f in dataclasses.fields(Settings)]
    unknown = sorted(set(doc) - set(known))
    if unknown:  # checked here, not by build(), so the message names the file, not the class
        raise ConfigError(f"{config_file or config.DEFAULT_CONFIG_FILE}: unknown table(s) "
                          f"{', '.join(unknown)}; known: {', '.join(known)}")
    return config.build(Settings, doc)


def _merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in top.items():
        if isinstance(v, Mapping):
            below = out.get(k)
            out[k] = _merge(below if isinstance(below, Mapping) else {}, v)
        elif v is not None:
            out[k] = v
    return out
