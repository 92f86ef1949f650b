from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import pytest
from approach_rl import config, settings
from approach_rl.errors import ConfigError


@dataclass(frozen=True)
class Inner:
    step_m: float = 0.4
    turns: tuple[int, ...] = (1, 2)


@dataclass(frozen=True)
class Outer:
    seed: int = 0
    mode: Literal["literal", "product"] = "literal"
    inner: Inner = field(default_factory=Inner)
    name: str | None = None


def test_build_nested_and_coerce():
    cfg = config.build(Outer, {"seed": 3, "inner": {"step_m": 1, "turns": [4, 5]}})
    assert cfg.seed == 3 and cfg.inner.step_m == 1.0 and cfg.inner.turns == (4, 5)


def test_unknown_key_is_an_error():
    with pytest.raises(ConfigError, match=r"\[t\]: unknown key\(s\) sed"):
        config.build(Outer, {"sed": 1}, where="t")


def test_wrong_type_names_key():
    with pytest.raises(ConfigError, match=r"\[t\.inner\] step_m = \"far\": expected a number"):
        config.build(Outer, {"inner": {"step_m": "far"}}, where="t")
    with pytest.raises(ConfigError, match="expected one of"):
        config.build(Outer, {"mode": "other"})


def test_load_toml_and_cli_override(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[evaluate]\nseed = 5\nepisodes = 100\n[sim]\nr2_form = "product"\n')
    cfg = settings.load(f, evaluate={"seed": 9, "episodes": None})
    assert (cfg.evaluate.seed, cfg.evaluate.episodes, cfg.sim.r2_form) == (9, 100, "product")


def test_missing_or_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="config file not found"):
        config.load_toml(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[x\n")
    with pytest.raises(ConfigError, match="invalid TOML"):
        config.load_toml(bad)


def test_hash_is_stable_and_sensitive():
    assert config.config_hash(Outer()) == config.config_hash(Outer())
    assert config.config_hash(Outer()) != config.config_hash(Outer(seed=1))


def test_the_paper_size_file_loads_and_gives_the_papers_window_counts():
    """configs/paper-size.toml stays a valid config, and its arithmetic (docs/data.md) still
    gives about 80,000 wearable and 60,000 camera windows for 20 participants x 6 activities."""
    from pathlib import Path

    cfg = settings.load(Path(__file__).resolve().parents[1] / "configs" / "paper-size.toml")
    pairs = cfg.synth.participants * len(cfg.ingest.activities)
    stride_s = cfg.ingest.wearable_stride_samples / 32  # the E4's 32 Hz; windows of 1,024 samples
    wearable_per_pair = int((cfg.synth.minutes * 60 - 32) // stride_s) + 1
    clip_frames = int(cfg.synth.minutes * 60 * cfg.synth.camera_clip_fraction * cfg.synth.camera_fps)
    camera_per_pair = 2 * ((clip_frames - 100) // cfg.ingest.camera_stride_frames + 1)
    assert 79_000 <= pairs * wearable_per_pair <= 81_000
    assert 59_000 <= pairs * camera_per_pair <= 61_000
    assert cfg.ar.patience_epochs < settings.Settings().ar.patience_epochs


def test_the_real_wrist_file_loads_and_sets_what_its_comment_says():
    from pathlib import Path

    cfg = settings.load(Path(__file__).resolve().parents[1] / "configs" / "real-wrist.toml")
    ar = cfg.ar
    assert ar.modalities == ("wearable",) and ar.model == "lstm"
    assert (ar.wearable_reading, ar.lstm_output) == ("summary", "mean")
    assert (ar.augment_rotation_deg, ar.batch_size, ar.patience_epochs, ar.epochs_max) == (30.0, 16, 15, 60)
    assert ar.weight_average == 0.99


def test_the_real_wrist_trees_file_loads_and_sets_what_its_comment_says():
    from pathlib import Path

    cfg = settings.load(Path(__file__).resolve().parents[1] / "configs" / "real-wrist-trees.toml")
    assert cfg.ar.modalities == ("wearable",) and cfg.ar.model == "gb"
