"""The simulated world (Sects. 3.2-3.4, 4.1): the user model and ``approach-rl
derive-ranges``, the Gymnasium environments ``approach_rl/Approach-v0`` and
``approach_rl/LastStep-v0`` and their numpy vector twins (docs/simulation.md)."""

from approach_rl.sim.config import SimConfig
from approach_rl.sim.core import END_REASONS
from approach_rl.sim.user_model import UserModel

__all__ = ["END_REASONS", "SimConfig", "UserModel"]
