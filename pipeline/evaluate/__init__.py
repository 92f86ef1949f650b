"""`approach-rl evaluate`: test P1 and P2 on fresh episodes; Tables 3-4, Fig. 4, proxemics and
the report, each beside the paper's published numbers (docs/evaluation.md).

Python API::

    from approach_rl import evaluate, runner, settings
    runner.run_stage(evaluate.STAGE, settings.load())   # cached like every stage
    evaluate.tables.table3(episodes_frame)    # any per-episode table (evaluate.schema)
"""

from __future__ import annotations

from approach_rl import lazy
from approach_rl.evaluate.config import EvaluateConfig
from approach_rl.evaluate.stage import STAGE, outputs, spec

__getattr__ = lazy.exports(__name__, {
    "execute": "approach_rl.evaluate.run",
    "Report": "approach_rl.evaluate.report",
    "write_report": "approach_rl.evaluate.report",
}, submodules=("figures", "report", "rollout", "tables"))

__all__ = ["STAGE", "EvaluateConfig", "Report", "execute", "outputs", "spec", "write_report"]
