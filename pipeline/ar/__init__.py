"""Activity recognition (Sect. 3.3.1): one recognizer per modality (the paper's two-layer LSTM,
or a 1D CNN, or window features and boosted trees: ``[ar] model``),
cross-validated on random and participant-grouped folds, and the out-of-fold prediction cache
the simulation draws from.

Python API::

    from approach_rl import ar, runner, settings
    runner.run_stage(ar.STAGE, settings.load())          # the `train-ar` stage, cached
    rec = ar.load_recognizer("models/ar_wearable.pt")    # inference on new windows
    proba = rec.predict_proba(X)                         # (N, len(rec.activities)), float32
"""

from approach_rl import lazy
from approach_rl.ar.config import ArConfig
from approach_rl.ar.stage import STAGE, ArResult

__getattr__ = lazy.exports(__name__, {"Recognizer": "approach_rl.ar.model",
                                      "load_recognizer": "approach_rl.ar.model",
                                      "write_cache": "approach_rl.ar.run"})

__all__ = ["STAGE", "ArConfig", "ArResult", "Recognizer", "load_recognizer", "write_cache"]
