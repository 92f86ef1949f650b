"""The demo raw dataset: ``approach-rl synth`` (docs/data.md, "The demo dataset")."""

from approach_rl.synth.config import SynthConfig
from approach_rl.synth.stage import SynthResult, run, spec

__all__ = ["SynthConfig", "SynthResult", "run", "spec"]
