"""The demo raw dataset: ``approach-rl synth`` (docs/data.md, "The demo dataset")."""

from approach_rl.synth.config import SynthConfig
from approach_rl.synth.stage import STAGE, SynthResult

__all__ = ["STAGE", "SynthConfig", "SynthResult"]
