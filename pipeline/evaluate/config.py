"""The `[evaluate]` table: how many test episodes, on which seed, and what goes in the report."""

from __future__ import annotations

from dataclasses import dataclass

FIGURES: tuple[str, ...] = ("trajectories", "fig4", "proxemics", "training_curves", "confusion")
"""Every figure the report can hold (``EvaluateConfig.figures`` picks among them)."""


@dataclass(frozen=True)
class EvaluateConfig:
    """How the trained P1 and P2 are tested and reported (docs/evaluation.md)."""

    episodes: int = 9000
    """Test episodes: 9,000 as in the paper's Table 4 (Sect. 4.4)."""
    seed: int = 1
    """Seed of the test episodes: the same worlds as train-policy's ``test_seed``, so the report
    and ``reports/policy/*_test.json`` agree for one model. Test seeds name an odd block of
    episode seeds and training seeds an even one (``sim.rollout``): no test episode repeats a
    training one."""
    batch_episodes: int = 9000
    """Episodes simulated side by side in one vectorized environment (memory, not results:
    each slot plays exactly one episode, so the batch size does not bias the sample)."""
    confidence_level: float = 0.95
    """Level of every confidence interval (Wilson for rates, Student t for means)."""
    greedy: bool = True
    """Test the policies greedily (arg-max action). The paper does not say; exploration belongs
    to training."""
    figures: tuple[str, ...] = FIGURES
    """Figures to draw, any of: trajectories (Fig. 3), fig4, proxemics, training_curves,
    confusion. Tables are always written."""
    trajectories: int = 6
    """Example trajectories in the Fig. 3 panel (one per activity while activities last)."""
    html: bool = True
    """Also write reports/report.html (cheap: the same markdown, rendered)."""
    all_seeds: bool = True
    """Also test the extra policy seeds of ``train-policy --seeds K`` (models/p1_seed<s>.pt),
    each on the same test episodes, and add intervals over seeds to every table."""

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ValueError(f"episodes: expected at least 1, got {self.episodes}")
        if self.batch_episodes < 1:
            raise ValueError(f"batch_episodes: expected at least 1, got {self.batch_episodes}")
        if not 0.5 <= self.confidence_level < 1:
            raise ValueError(
                f"confidence_level: expected a level in [0.5, 1), got {self.confidence_level}"
            )
        unknown = sorted(set(self.figures) - set(FIGURES))
        if unknown:
            raise ValueError(
                f"figures: unknown {', '.join(unknown)}; known: {', '.join(FIGURES)}"
            )
