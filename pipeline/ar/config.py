"""The `[ar]` table: the recognizers' structure, how a window becomes a sequence, training and
cross-validation. Every default the paper leaves open is argued in docs/activity_recognition.md."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from typing import Annotated, Literal

from approach_rl.config import In, NonNegInt, PosFloat, PosInt, Seed, Threads, check_fields, show

MODALITIES: tuple[str, ...] = ("wearable", "camera")
"""The two recognizers, in the order they are trained and stored."""

SUMMARY_BANDS = 4
"""Power bands of the LSTM's step summary (ar/model.py ``step_summary``), defined here so the
settings check below stays torch-free."""
SUMMARY_MIN_SAMPLES = 2 * SUMMARY_BANDS
"""Samples a wearable step must hold for its summary: k samples give k / 2 frequency bins above
the mean, one band needs at least one."""

Units = Annotated[int, In("[1, 4096]", "the paper's grid spans 40-100")]

WHERE_IT_RUNS = ("fold_workers", "grid_executor", "grid_workers", "grid_address")
"""[ar] fields that change where the fits run, never a number: changing them re-runs nothing,
and a model file trained under other values is the same model."""

SPLIT_KINDS: tuple[str, ...] = ("grouped", "random")
"""Participant-grouped folds (honest) and stratified random folds over windows (the paper says
only "fivefold cross-validation", Sect. 3.3.1; random folds are the reading its 97.40% implies)."""


@dataclass(frozen=True)
class ArConfig:
    """The activity recognizers (Sect. 3.3.1: two LSTMs; a CNN or boosted trees as options), cross-validated, and the prediction cache."""

    model: Literal["lstm", "cnn", "gb"] = "lstm"
    """Recognizer family: the paper's two stacked LSTMs, a 1D convolutional net (ar/cnn.py)
    that reads every sample, or ``gb``: window features and scikit-learn's gradient-boosted
    trees with its defaults (ar/trees.py; needs ``pip install 'approach-rl[gb]'`` to train, not
    to load). The ``*_steps`` readings apply to the LSTM only, the training keys (epochs,
    batches, rates, augmentation) to the nets only; for ``gb`` an "epoch" is a boosting
    iteration. All write the same prediction cache and model file."""
    units: tuple[Units, Units] = (52, 46)
    """LSTM units of the first and second layer: the paper's grid-search winner (Sect. 3.3.1)."""
    wearable_steps: PosInt = 32
    """Time steps the 3072 wearable floats (1024 samples x 3 axes) are read as; each step holds
    1024 / steps consecutive samples. 32 (one second of E4 data, 96 values a step) was the most
    accurate reading on the demo data's grouped folds and the fastest; 1024 is the literal one."""
    wearable_reading: Literal["samples", "summary"] = "samples"
    """What the LSTM reads at each wearable step: ``samples``, its raw values (the literal
    reading of "the readings forming the input of the net", Sect. 3.3.1), or ``summary``, 36
    statistics of them (per axis and the magnitude: mean, standard deviation, minimum, maximum,
    mean absolute change, log power in four bands of 0-16 Hz), batch-normalised. The paper only
    fixes the 3072 input floats. Participant-grouped accuracy, samples -> summary (with
    ``lstm_output = "mean"``): WISDM 72.6 -> 84.2%, DSADS 44.8 -> 70.0%, but the demo
    88.2 -> 84.1% (random folds 92.9 -> 86.5%), so the default stays the literal reading
    (docs/activity_recognition.md)."""
    lstm_output: Literal["last", "mean"] = "last"
    """What the softmax layer reads: the second LSTM layer's output at the last step (the usual
    many-to-one reading), or averaged over the steps (the paper does not say). The mean helps
    the summary reading (DSADS grouped 56.7 -> 64.8% in the first trial) and the camera a
    little (demo grouped / random 92.2 / 97.0 -> 92.3 / 97.7%), and hurts the samples reading
    (DSADS 44.8 -> 39.5%)."""
    camera_steps: PosInt = 50
    """Time steps the 3600 camera floats (100 frames x 36 joint coordinates) are read as; each
    step holds 100 / steps consecutive frames. 50 (two frames a step) was as accurate as one
    frame a step on the demo data and trains 1.7x more windows/s."""
    cnn_channels: Annotated[int, In("[1, 1024]")] = 64
    """Width of each of the CNN's three convolution blocks (``model = "cnn"`` only)."""
    modalities: tuple[str, ...] = MODALITIES
    """Which recognizers to train: any of wearable, camera."""
    epochs_max: PosInt = 40
    """Upper bound on training epochs per fit; early stopping usually ends sooner. The paper's
    runs converged at about 50 (wearable) and 120 (camera) epochs on 80k and 60k windows."""
    patience_epochs: NonNegInt = 6
    """Early stopping: epochs without a lower validation error rate before training stops (the
    best epoch's weights are kept)."""
    batch_size: PosInt = 64
    """Windows per RMSprop step."""
    learning_rate: PosFloat = 1e-3
    """RMSprop learning rate (Keras' default, which the paper's RMSprop most likely used)."""
    rmsprop_rho: Annotated[float, In("[0, 1)")] = 0.9
    """RMSprop decay of the squared-gradient average (Keras' default; torch's is 0.99)."""
    lr_schedule: Literal["constant", "cosine"] = "constant"
    """Learning rate over a fit's planned epochs: constant (the paper's), or cosine-annealed from
    ``learning_rate`` to 0 over ``epochs_max`` (over the fixed epochs when there is no early
    stopping)."""
    weight_average: Annotated[float, In("[0, 1)")] = 0.0
    """Decay of an exponential moving average of the weights, updated after every RMSprop step
    (the plain mean of the steps so far while they are fewer than 1 / (1 - decay));
    validation, early stopping and the kept model use the average (an ensemble of the last
    ~1 / (1 - decay) steps along the trajectory). 0: off, the last step's weights."""
    augment_rotation_deg: Annotated[float, In("[0, 180]")] = 10.0
    """Wearable training windows only: each is rotated by a random angle up to this (uniform,
    about a random axis), a band worn differently. 0: off (the paper's training)."""
    augment_scale: Annotated[float, In("[0, 1)")] = 0.2
    """Wearable training windows only: each is multiplied by 1 + U(-s, s), another wrist's
    movement amplitude. 0: off."""
    augment_shift_samples: Annotated[int, In("[0, 1024]")] = 32
    """Wearable training windows only: each is rolled in time by a random 0..n samples (circular),
    so a step of the LSTM reading does not always start at the same phase of a movement. 0: off."""
    augment_jitter_g: Annotated[float, In("[0, 1]")] = 0.02
    """Wearable training windows only: Gaussian noise of this standard deviation (g) on every
    sample. 0: off."""
    folds: Annotated[int, In("[2, inf)")] = 5
    """Cross-validation folds (the paper's fivefold)."""
    split_kinds: tuple[str, ...] = SPLIT_KINDS
    """Which fold kinds to run and report: grouped (no participant in both train and test) and
    random (stratified over windows, the paper's; overlapping windows leak across its folds)."""
    cache_split: Literal["grouped", "random"] = "grouped"
    """Which split kind's out-of-fold probabilities fill data/processed/ar_predictions.h5."""
    early_stopping: bool = True
    """Stop each fold's fit on a validation hold-out (``patience_epochs``), as the paper did.
    False: every fold and the final fit train exactly ``epochs_max`` epochs on the whole
    training fold. On a small real cohort the grouped hold-out is one or two people, whose
    noise stops the LSTM after a few epochs: on DSADS (8 people), 80 epochs without it gave
    66.6% against 52.0% over three seeds (docs/activity_recognition.md)."""
    validation_fraction: Annotated[float, In("(0, 1)")] = 0.15
    """Share of each training fold held out for early stopping: whole participants for the
    grouped split, stratified windows for the random split."""
    random_epochs: Literal["early_stopping", "from_grouped"] = "from_grouped"
    """How the random-split folds are trained when the grouped split also runs: for the median
    best epoch of the grouped folds, on the whole training fold (saves the patience epochs and
    the validation passes), or with their own early stopping."""
    final_fit: bool = True
    """Fit each recognizer once more on all windows, for the median best epoch of the cache
    split's folds, and save it to models/ar_<modality>.pt."""
    seed: Seed = 0
    """Seed of fold assignment, weight initialisation and shuffling."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where to train: auto is cuda when available, else cpu."""
    cpu_threads: Threads = 1
    """torch threads on CPU (0: all cores, up to 8). One: a second thread gains this small LSTM
    little and loses badly when the cores are shared (docs/activity_recognition.md). Fixed per
    run, so a seed gives the same numbers on one machine."""
    fold_workers: Threads = 0
    """Cross-validation folds trained at once on CPU, each on its own thread (0: one per core,
    at most ``folds``). Results do not depend on it."""
    autocast_bf16: bool = False
    """Train under bfloat16 autocast (weights stay float32; validation and inference run in
    float32). Off by default: it changes the numbers, and a CPU without bf16 instructions has no
    bf16 LSTM (refused before any stage runs; docs/activity_recognition.md)."""
    grid: bool = False
    """Also run the paper's grid search over both layers' units (long: 121 pairs x folds)."""
    grid_units: tuple[Units, Units, Units] = (40, 100, 6)
    """Grid search range: first, last, step (the paper's 40-100, step 6)."""
    grid_split: Literal["grouped", "random"] = "grouped"
    """Fold kind the grid search is cross-validated on."""
    grid_executor: Literal["local", "ray", "inline"] = "local"
    """Where the grid's (units pair, fold) fits run: local worker processes, Ray tasks (on a
    cluster with ``grid_address``; docs/sweep.md), or this process one at a time. The rows do
    not depend on it: every fit runs on ``cpu_threads`` threads from its own seeded stream."""
    grid_workers: Threads = 0
    """Local grid fits at once (0: one per core)."""
    grid_address: str = ""
    """Ray: ``auto`` or HOST:PORT joins a running cluster; empty starts a local instance."""

    def __post_init__(self) -> None:
        check_fields(self)
        for name, allowed in (("modalities", MODALITIES), ("split_kinds", SPLIT_KINDS)):
            values = getattr(self, name)
            bad = [v for v in values if v not in allowed]
            if bad or not values or len(set(values)) != len(values):
                raise ValueError(
                    f"{name}: expected distinct values among {', '.join(allowed)}, got {list(values)}"
                )
        if self.cache_split not in self.split_kinds:
            raise ValueError(
                f"cache_split: {show(self.cache_split)} must be one of split_kinds {show(list(self.split_kinds))}"
            )
        if self.grid and self.model != "lstm":
            raise ValueError(f"grid: the units grid searches the LSTM's units; with model = {show(self.model)} "
                             "every pair would train the same net: set model = \"lstm\" or grid = false")
        if not self.early_stopping and self.model == "gb":
            raise ValueError("early_stopping: the trees keep scikit-learn's own stopping rule; "
                             "set early_stopping = true with model = \"gb\"")
        if self.model == "gb" and importlib.util.find_spec("sklearn") is None:
            raise ValueError("model: 'gb' trains with scikit-learn, an optional extra: pip install 'approach-rl[gb]'")
        if self.grid and self.grid_executor == "ray" and importlib.util.find_spec("ray") is None:
            raise ValueError("grid_executor: 'ray' needs Ray, an optional extra: pip install 'approach-rl[ray]'")
        per_step = 1024 // self.wearable_steps if 1024 % self.wearable_steps == 0 else 0
        if self.model == "lstm" and self.wearable_reading == "summary" and 0 < per_step < SUMMARY_MIN_SAMPLES:
            raise ValueError(f"wearable_reading: a step summary needs at least {SUMMARY_MIN_SAMPLES} samples a step, "
                             f"but wearable_steps = {self.wearable_steps} leaves {per_step}: set wearable_steps "
                             f"<= {1024 // SUMMARY_MIN_SAMPLES} or wearable_reading = \"samples\"")
        if self.grid_units[1] < self.grid_units[0]:
            raise ValueError(f"grid_units: expected (first, last, step) with first <= last, got {self.grid_units}")

    def steps(self, modality: str) -> int:
        """Time steps of ``modality``'s input reading: the configured one for the LSTM, one per
        sample (1024 wearable, 100 camera frames) for the CNN and the trees."""
        if self.model in ("cnn", "gb"):
            return 1024 if modality == "wearable" else 100
        return self.wearable_steps if modality == "wearable" else self.camera_steps

    @property
    def augments(self) -> bool:
        return bool(self.augment_rotation_deg or self.augment_scale or self.augment_jitter_g
                    or self.augment_shift_samples)
