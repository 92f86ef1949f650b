from __future__ import annotations

import json

import pytest
from approach_rl import ACTIVITIES
from approach_rl.errors import ConfigError, InputError
from approach_rl.settings import load
from approach_rl.sim.config import ActivityOverride
from approach_rl.sim.user_model import UserModel, resolve


def test_paper_tables_1_and_2():
    um = UserModel.paper()
    assert list(um.activities) == list(ACTIVITIES)
    coffee = um.activities["Coffee"]
    assert coffee.threshold_m == 2.1 and coffee.near == (0.22, 0.79) and coffee.far == (0.51, 1.0)
    assert um.activities["Iron"].stopping_range_m == (1.8, 3.0)
    assert um.activities["PC"].stopping_range_m == (0.3, 1.5)
    assert "doi:10.1007/s12369-023-01044-7" in um.citation


def test_save_load_roundtrip(tmp_path):
    um = UserModel.paper()
    path = um.save(tmp_path / "um.json")
    assert UserModel.load(path).activities == um.activities


def test_load_errors(tmp_path):
    with pytest.raises(InputError, match="derive-ranges"):
        UserModel.load(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(InputError, match="bad.json:1: expected JSON"):
        UserModel.load(bad)
    doc = UserModel.paper().to_dict()
    doc["activities"]["PC"]["near"] = [0.9, 0.1]
    bad.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"activities.PC.near: expected \[min, max\]"):
        UserModel.load(bad)
    del doc["activities"]["TV"]
    bad.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"missing \['TV'\]"):
        UserModel.load(bad)


def test_toml_edits_the_user_model(tmp_path):
    toml = tmp_path / "approach-rl.toml"
    toml.write_text('[sim]\nfov_deg = 60\n[sim.user_model.Phone]\nfar = [0.4, 0.5]\nthreshold_m = 2.0\n')
    cfg = load(toml).sim
    um = resolve(None, cfg.user_model)
    assert um.activities["Phone"].far == (0.4, 0.5) and um.activities["Phone"].threshold_m == 2.0
    assert um.activities["Phone"].near == UserModel.paper().activities["Phone"].near
    toml.write_text("[sim.user_model.Yoga]\nthreshold_m = 1.0\n")
    with pytest.raises(ConfigError, match=r"\[sim.user_model\]: unknown activity\(s\) Yoga; known: PC"):
        load(toml)  # refused with the settings, before any stage builds the world
    with pytest.raises(InputError, match="got 'Yoga'"):
        resolve(None, {"Yoga": ActivityOverride(threshold_m=1.0)})
