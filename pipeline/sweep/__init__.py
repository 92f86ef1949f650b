"""``approach-rl sweep``: many variants of the pipeline (a grid of overrides times seeds), their
common stages run once and shared by content hash, on worker processes or a Ray cluster
(docs/sweep.md)."""

from approach_rl.sweep.grid import SEED_KEYS, Variant, parse_sets, read_spec, variants
from approach_rl.sweep.run import SweepResult, run_sweep

__all__ = ["SEED_KEYS", "SweepResult", "Variant", "parse_sets", "read_spec", "run_sweep", "variants"]
