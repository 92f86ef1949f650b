"""The simulated world a policy trains in: the sim config, user model, prediction cache, envs."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from approach_rl import errors
from approach_rl.console import warn
from approach_rl.paths import Paths
from approach_rl.sim import core
from approach_rl.sim.config import SimConfig
from approach_rl.sim.predictions import PredictionPools
from approach_rl.sim.user_model import UserModel

Navigator = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class World:
    """Everything an env needs, resolved once per training run."""

    sim_config: Any
    user_model: Any
    predictions: Any
    user_model_path: Path
    predictions_path: Path | None

    @functools.cached_property
    def sim(self) -> core.World:
        """The batch kernel's lookup tables for this world (built on first use, once)."""
        return core.World.build(self.sim_config, self.user_model, self.predictions)


def load_world(paths: Paths, *, sim_cfg: SimConfig | None = None, quiet: bool = False) -> World:
    """Read the user model (required) and the prediction cache (optional) for the envs.

    Without ``user_model.json``: run derive-ranges first. Without the prediction cache the
    simulation's stand-in recognizer is used, with a warning, so policies train before train-ar.
    """
    if not paths.user_model.exists():
        raise errors.missing(paths.user_model, "derive-ranges")
    user_model = UserModel.load(paths.user_model)
    sim_cfg = sim_cfg or SimConfig()
    predictions: Any = None
    pred_path: Path | None = None
    if paths.ar_predictions.exists():
        pred_path = paths.ar_predictions
        predictions = PredictionPools.load(pred_path)
        # a one-modality dataset: that band's observations come from the stand-in, not the user's data
        for m in predictions.stand_in_modalities if not quiet else ():
            band = "<=" if m == "camera" else ">"
            warn(f"{pred_path} has no {m} predictions (train-ar had no {m} windows): the simulation "
                 f"uses its stand-in {m} recognizer at d {band} {sim_cfg.wearable_above_m:g} m")
    elif not quiet:
        warn(f"{paths.ar_predictions} not found: using the simulation's stand-in recognizer "
             "(run `approach-rl train-ar` for the real one)")
    return World(sim_cfg, user_model, predictions, paths.user_model, pred_path)
