"""Registers ``approach_rl/Approach-v0`` and ``approach_rl/LastStep-v0`` with Gymnasium,
each with a ``vector_entry_point`` so ``gymnasium.make_vec(ID, num_envs=N,
vectorization_mode="vector_entry_point")`` returns the vector twin.

Approach-v0's ``max_episode_steps`` is the env's own limit (``SimConfig().max_steps``): under
``gym.make`` the TimeLimit wrapper ends the same step the env truncates itself (with the
timeout penalty), and ``make_vec`` hands it to the vector twin as its limit (no wrapper).
LastStep-v0 has none: every episode terminates after one step, and a TimeLimit of 1 would
also mark each one truncated. Every constructor takes ``project_dir`` (a project folder whose
approach-rl.toml ``[sim]``, data/processed/user_model.json and ar_predictions.h5 define the
world: ``sim.project``)."""

from __future__ import annotations

import gymnasium as gym
from approach_rl.sim.config import SimConfig

APPROACH_ID = "approach_rl/Approach-v0"
LAST_STEP_ID = "approach_rl/LastStep-v0"

_ENVS = {
    APPROACH_ID: ("approach_rl.sim.approach_env:ApproachEnv", "approach_rl.sim.vector:ApproachVectorEnv",
                  SimConfig().max_steps),
    LAST_STEP_ID: ("approach_rl.sim.last_step_env:LastStepEnv", "approach_rl.sim.vector:LastStepVectorEnv", None),
}

for _id, (_entry, _vector, _limit) in _ENVS.items():
    if _id not in gym.registry:  # re-importing must not warn about overriding
        gym.register(id=_id, entry_point=_entry, vector_entry_point=_vector, max_episode_steps=_limit)
