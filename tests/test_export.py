from __future__ import annotations

import importlib
import importlib.util
import json

import numpy as np
import pytest
import torch
from approach_rl import errors
from approach_rl.cli.main import app
from approach_rl.paths import Paths
from approach_rl.policy import PolicyNet, action_names, export, load_policy, save_policy
from approach_rl.policy.trainer import init_weights
from approach_rl.sim.config import SimConfig
from typer.testing import CliRunner

runner = CliRunner()


@pytest.fixture
def models(in_tmp):
    paths = Paths()
    for which, k in (("p1", 3), ("p2", 4)):
        net = init_weights(PolicyNet(k), 3, which)
        net.set_normalization(np.random.default_rng(0).normal(1.0, 2.0, (64, 12)))
        save_policy(net, paths.policy_model(which), {"which": which, "config": {"seed": 3},
                                                            "actions": list(action_names(which, SimConfig()))})
    return paths


def _states(n=256):
    return np.random.default_rng(1).normal(0.0, 2.0, (n, 12)).astype(np.float32)


@pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")
def test_torchscript_gives_the_same_probabilities(models):
    written = export("p1", paths=models, fmt="torchscript")
    scripted = torch.jit.load(str(written[0]))
    obs = _states()
    expected = load_policy(models.policy_model("p1")).probs(obs)
    with torch.no_grad():
        got = scripted(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-7)


def test_sidecar_documents_the_input_vector(models):
    export("p2", paths=models, fmt="torchscript")
    meta = json.loads((models.models / "export" / "p2.json").read_text())
    names = [f["name"] for f in meta["input"]["fields"]]
    assert names[:2] == ["d_m", "alpha_rad"] and len(names) == 12
    assert meta["actions"] == ["last_step_0.0m", "last_step_0.3m", "last_step_0.6m", "last_step_0.9m"]
    assert meta["files"] == {"torchscript": "p2.torchscript.pt"}


def test_onnx_without_onnx_gives_the_install_hint(models, monkeypatch):
    module = importlib.import_module("approach_rl.policy.exporting")
    monkeypatch.setattr(module, "onnx_available", lambda: False)
    with pytest.raises(errors.ApproachRLError, match="pip install onnx onnxscript"):
        export("p1", paths=models, fmt="onnx")


@pytest.mark.skipif(importlib.util.find_spec("onnxruntime") is None, reason="onnxruntime not installed")
def test_onnx_gives_the_same_probabilities(models):
    import onnxruntime as ort

    path = [p for p in export("p1", paths=models, fmt="all") if p.suffix == ".onnx"][0]
    obs = _states()
    got = ort.InferenceSession(str(path)).run(None, {"obs": obs})[0]
    np.testing.assert_allclose(got, load_policy(models.policy_model("p1")).probs(obs), atol=1e-5)


def test_cli_exports_both_policies(models):
    r = runner.invoke(app, ["export", "--format", "torchscript"])
    assert r.exit_code == 0, r.output
    assert {p.name for p in (models.models / "export").iterdir()} >= {
        "p1.torchscript.pt", "p1.json", "p2.torchscript.pt", "p2.json"}


def test_export_without_a_model_names_train_policy(in_tmp):
    with pytest.raises(errors.MissingArtifactError, match="run `approach-rl train-policy p2` first"):
        export("p2", paths=Paths())


def test_bad_format_is_a_config_error(models):
    r = runner.invoke(app, ["export", "p1", "--format", "tflite"])
    assert r.exit_code == 2 and "expected auto, torchscript, onnx or all" in r.output
