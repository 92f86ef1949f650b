"""Registers ``approach_rl/Approach-v0`` and ``approach_rl/LastStep-v0`` with Gymnasium,
each with a ``vector_entry_point`` so ``gymnasium.make_vec(ID, num_envs=N,
vectorization_mode="vector_entry_point")`` returns the numpy twin."""

from __future__ import annotations

import gymnasium as gym

APPROACH_ID = "approach_rl/Approach-v0"
LAST_STEP_ID = "approach_rl/LastStep-v0"

_ENVS = {
    APPROACH_ID: ("approach_rl.sim.approach_env:ApproachEnv", "approach_rl.sim.vector:ApproachVectorEnv"),
    LAST_STEP_ID: ("approach_rl.sim.last_step_env:LastStepEnv", "approach_rl.sim.vector:LastStepVectorEnv"),
}

for _id, (_entry, _vector) in _ENVS.items():
    if _id not in gym.registry:  # re-importing must not warn about overriding
        gym.register(id=_id, entry_point=_entry, vector_entry_point=_vector)
