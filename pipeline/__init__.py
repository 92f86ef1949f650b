"""approach-rl: robotic approaching behaviour driven by user activity and disengagement.

A reproduction of Raggioli, D'Asaro and Rossi, "Deep Reinforcement Learning for Robotic
Approaching Behavior Influenced by User Activity and Disengagement", Int J Soc Robot (2023),
doi:10.1007/s12369-023-01044-7.

Importing the package registers the Gymnasium environments ``approach_rl/Approach-v0`` and
``approach_rl/LastStep-v0``.
"""

from __future__ import annotations

__version__ = "0.1.0"

ACTIVITIES: tuple[str, ...] = ("PC", "Phone", "TV", "Coffee", "Iron", "Couch")
"""The paper's six activities of daily living, in the order used for probability vectors."""


def paper_activities(names: tuple[str, ...] | list[str]) -> bool:
    """Whether ``names`` are the paper's six in its order (case aside): the simulation reads
    activities by position, its stopping ranges and Tables 1-2 are theirs."""
    return [str(a).lower() for a in names] == [a.lower() for a in ACTIVITIES]

PAPER_CITATION = (
    "L. Raggioli, F. A. D'Asaro, S. Rossi, \"Deep Reinforcement Learning for Robotic Approaching "
    "Behavior Influenced by User Activity and Disengagement\", International Journal of Social "
    "Robotics (2023), doi:10.1007/s12369-023-01044-7 (CC BY 4.0)"
)

try:  # the simulation registers itself; a partial checkout without it still imports
    from approach_rl.sim import registration as _registration  # noqa: F401
except ImportError:  # pragma: no cover
    pass
