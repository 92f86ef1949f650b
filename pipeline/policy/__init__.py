"""REINFORCE policies P1 (navigation: FWD, L, R) and P2 (last step: 0.0-0.9 m), and export.

Public API::

    train(which, cfg=None, *, paths, force, config_file, navigator, resume, seeds, **overrides)
    run(cfg=None, *, paths, force, config_file)      # P1 then P2, as `approach-rl run` does
    spec(cfg=None, paths, *, which="p1", ...)        # StageSpec of `train-policy <which>`
    load_policy(path) -> PolicyNet                   # .act(obs, greedy=True, rng=None), .probs(obs)
    export(which, *, paths, fmt="auto", out_dir=None) -> list[Path]
"""

from __future__ import annotations

from approach_rl.policy.config import P2Config, PoliciesConfig, PolicyConfig
from approach_rl.policy.export import export
from approach_rl.policy.net import OBS_FIELDS, PolicyNet, action_names, load_policy, save_policy
from approach_rl.policy.stage import outputs, run, spec, train

__all__ = [
    "OBS_FIELDS",
    "P2Config",
    "PoliciesConfig",
    "PolicyConfig",
    "PolicyNet",
    "action_names",
    "export",
    "load_policy",
    "outputs",
    "run",
    "save_policy",
    "spec",
    "train",
]
