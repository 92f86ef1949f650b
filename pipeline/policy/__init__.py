"""REINFORCE policies P1 (navigation: FWD, L, R) and P2 (last step: 0.0-0.9 m), and export.

Public API::

    train_stage(which, *, seeds=1, resume=False)     # `train-policy <which>`, for runner.run_stage
    other_reading_stage()                            # P2 under the other r2_form (the report's Readings)
    load_policy(path) -> PolicyNet                   # .act(obs, greedy=True, rng=None), .probs(obs)
    export(which, *, paths, fmt="auto", out_dir=None) -> list[Path]
"""

from __future__ import annotations

from approach_rl import lazy
from approach_rl.policy.config import P2Config, PoliciesConfig, PolicyConfig
from approach_rl.policy.stage import (
    OTHER_P2,
    other_reading,
    other_reading_stage,
    outputs,
    sim_hash_config,
    sim_hash_config_of,
    spec,
    train_stage,
)

__getattr__ = lazy.exports(__name__, {
    "export": "approach_rl.policy.exporting",
    "train": "approach_rl.policy.training",
    **{name: "approach_rl.policy.net" for name in
       ("OBS_FIELDS", "PolicyNet", "action_names", "load_policy", "save_policy")},
})

__all__ = [
    "OBS_FIELDS",
    "OTHER_P2",
    "P2Config",
    "PoliciesConfig",
    "PolicyConfig",
    "PolicyNet",
    "action_names",
    "export",
    "load_policy",
    "other_reading",
    "other_reading_stage",
    "outputs",
    "save_policy",
    "sim_hash_config",
    "sim_hash_config_of",
    "spec",
    "train",
    "train_stage",
]
