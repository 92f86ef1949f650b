"""Wearable (E4, generic CSV) and pose (OpenPose, COCO-17) readers and windowing: ``approach-rl
ingest`` (docs/data.md)."""

from approach_rl.ingest.config import IngestConfig
from approach_rl.ingest.stage import STAGE, IngestResult

__all__ = ["STAGE", "IngestConfig", "IngestResult"]
