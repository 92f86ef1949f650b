"""A project folder as a world: the envs' ``project_dir`` argument.

``gym.make("approach_rl/Approach-v0", project_dir=".")`` must be the world `approach-rl
train-policy` trains in there: that folder's ``approach-rl.toml`` ``[sim]`` table (each key
checked as the CLI checks it), its ``data/processed/user_model.json`` and its ``ar_predictions.h5``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from approach_rl import config
from approach_rl.config import DEFAULT_CONFIG_FILE
from approach_rl.errors import ConfigError
from approach_rl.paths import Paths
from approach_rl.sim import core
from approach_rl.sim.config import SimConfig


def sim_config(project_dir: str | Path) -> SimConfig | None:
    """The ``[sim]`` table of the project's ``approach-rl.toml`` (None without one), checked
    key by key as the CLI checks it. The other tables are the stages' business: an env must
    not refuse a project over a ``[policy]`` size, or over the memory ``settings.load`` checks
    them against."""
    root = Path(project_dir)
    if not root.is_dir():
        raise ConfigError(f"project_dir: no such folder {str(root)!r}")
    file = root / DEFAULT_CONFIG_FILE
    if not file.is_file():
        return None
    table = config.load_toml(file).get("sim", {})
    if not isinstance(table, Mapping):
        raise ConfigError(f"{file}: sim: expected a table [sim], got {config.show(table)}")
    try:
        return config.build(SimConfig, table, where="sim")
    except ConfigError as exc:
        raise ConfigError(f"{file}: {exc}") from None


def build_world(config: SimConfig | None = None, user_model=None, predictions=None,
                project_dir: str | Path | None = None) -> core.World:
    """:meth:`core.World.build`, with each of ``config``, ``user_model`` and ``predictions``
    not given taken from ``project_dir`` where the project has it (else the defaults: the
    paper's tables, the stand-in recognizer)."""
    if project_dir is None:
        return core.World.build(config, user_model, predictions)
    root = Path(project_dir)
    config = config or sim_config(root)
    default = Paths()
    paths = Paths(**{k: root / getattr(default, k) for k in ("raw", "processed", "models", "reports")})
    if user_model is None and paths.user_model.is_file():
        user_model = paths.user_model
    if predictions is None and paths.ar_predictions.is_file():
        predictions = paths.ar_predictions
    return core.World.build(config, user_model, predictions)
