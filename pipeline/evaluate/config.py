"""The `[evaluate]` table: how many test episodes, on which seed, and what goes in the report."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from approach_rl.config import Episodes, In, NonNegInt, PosInt, WorldSeed, check_fields

FIGURES: tuple[str, ...] = ("trajectories", "fig4", "table4", "proxemics", "training_curves", "confusion")
"""Every figure the report can hold (``EvaluateConfig.figures`` picks among them)."""


@dataclass(frozen=True)
class EvaluateConfig:
    """How the trained P1 and P2 are tested and reported (docs/evaluation.md)."""

    episodes: Episodes = 9000
    """Test episodes: 9,000 as in the paper's Table 4 (Sect. 4.4)."""
    seed: WorldSeed = 1
    """Seed of the test episodes: the same worlds as train-policy's ``test_seed``, so the report
    and ``reports/policy/*_test.json`` agree for one model. Test seeds name an odd block of
    episode seeds and training seeds an even one (``sim.rollout``): no test episode repeats a
    training one."""
    batch_episodes: PosInt = 9000
    """Episodes simulated side by side in one vectorized environment (memory, not results:
    each slot plays exactly one episode, so the batch size does not bias the sample)."""
    confidence_level: Annotated[float, In("[0.5, 1)")] = 0.95
    """Level of every confidence interval (Wilson for rates, Student t for means)."""
    greedy: bool = True
    """Test the policies greedily (arg-max action). The paper does not say; exploration belongs
    to training."""
    figures: tuple[str, ...] = FIGURES
    """Figures to draw, any of: trajectories (Fig. 3), fig4, proxemics, training_curves,
    confusion. Tables are always written."""
    trajectories: NonNegInt = 6
    """Example trajectories in the Fig. 3 panel (one per activity while activities last)."""
    html: bool = True
    """Also write reports/report.html (cheap: the same markdown, rendered)."""
    all_seeds: bool = True
    """Also test the extra policy seeds of ``train-policy --seeds K`` (models/p1_seed<s>.pt),
    each on the same test episodes, and add intervals over seeds to every table."""

    def __post_init__(self) -> None:
        check_fields(self)
        if len(set(self.figures)) != len(self.figures):
            raise ValueError(f"figures: expected distinct names, got {list(self.figures)}")
        unknown = sorted(set(self.figures) - set(FIGURES))
        if unknown:
            raise ValueError(
                f"figures: unknown {', '.join(unknown)}; known: {', '.join(FIGURES)}"
            )
