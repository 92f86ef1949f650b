"""E4 and OpenPose parsers and windowing: ``approach-rl ingest`` (docs/data.md)."""

from approach_rl.ingest.config import IngestConfig
from approach_rl.ingest.stage import IngestResult, run, spec

__all__ = ["IngestConfig", "IngestResult", "run", "spec"]
