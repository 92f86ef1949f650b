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
