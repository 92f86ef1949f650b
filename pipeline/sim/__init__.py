"""The simulated world (Sects. 3.2-3.4, 4.1): user model, `approach-rl derive-ranges`,
Gymnasium environments ``approach_rl/Approach-v0`` and ``approach_rl/LastStep-v0`` and their
numpy vector twins."""

from approach_rl.sim.core import END_REASONS

__all__ = ["END_REASONS"]
