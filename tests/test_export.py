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
    with pytest.raises(errors.ApproachRLError, match=r"pip install onnx \(or use --format torchscript\)"):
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


def test_a_format_not_written_is_removed_so_no_older_export_stays(models, monkeypatch):
    # an ONNX file of an older model stayed beside a fresh TorchScript one and chose other steps
    module = importlib.import_module("approach_rl.policy.exporting")
    out = models.models / "export"
    out.mkdir(parents=True)
    (out / "p2.onnx").write_bytes(b"an older model's export")
    monkeypatch.setattr(module, "onnx_available", lambda: False)
    export("p2", paths=models, fmt="auto")
    assert sorted(p.name for p in out.iterdir()) == ["p2.json", "p2.torchscript.pt"]


def test_a_p2_file_is_not_exported_as_p1(models):
    models.policy_model("p1").write_bytes(models.policy_model("p2").read_bytes())
    with pytest.raises(errors.InputError, match="p1.pt: expected a P1 policy, got a P2 one"):
        export("p1", paths=models, fmt="torchscript")
    assert not (models.models / "export").exists()


def test_every_name_and_model_is_checked_before_anything_is_written(models):
    r = runner.invoke(app, ["export", "p1", "p3", "--format", "torchscript"])
    assert r.exit_code == 2 and "expected p1, p2, p2-other, got 'p3'" in r.output
    models.policy_model("p2").write_bytes(b"truncated")
    r = runner.invoke(app, ["export", "--format", "torchscript"])
    assert r.exit_code != 0 and "Traceback" not in r.output
    assert not (models.models / "export").exists()


def test_out_must_be_a_folder(models):
    (models.models / "afile").write_text("x")
    r = runner.invoke(app, ["export", "p1", "--out", str(models.models / "afile")])
    assert r.exit_code == 2 and "expected a folder, got a file" in r.output


def test_a_policy_with_a_nan_weight_is_refused(models):
    net = load_policy(models.policy_model("p1"))
    with torch.no_grad():
        net.l2.weight[0, 0] = float("nan")
    save_policy(net, models.policy_model("p1"), net.meta)
    with pytest.raises(errors.InputError, match="expected finite weights, got NaN or infinity"):
        load_policy(models.policy_model("p1"))


def test_sidecar_gives_what_robot_code_needs(models):
    sim = SimConfig()
    from approach_rl import config

    for which in ("p1", "p2"):
        net = load_policy(models.policy_model(which))
        save_policy(net, models.policy_model(which), {**net.meta, "sim_config": config.to_dict(sim)})
    models.policy_model("p2_other").write_bytes(models.policy_model("p2").read_bytes())
    export(["p1", "p2-other"], paths=models, fmt="torchscript")
    p1 = json.loads((models.models / "export" / "p1.json").read_text())
    assert p1["actions_move_m_turn_deg"] == {"FWD": [0.4, 0.0], "L": [0.0, 30.0], "R": [0.0, -30.0]}
    assert p1["stopping_ranges_m"]["PC"] == [0.3, 1.5] and p1["world"]["fov_deg"] == 55.0
    assert "predicts" in p1["handover"] and len(p1["source_sha256"]) == 64
    other = json.loads((models.models / "export" / "p2-other.json").read_text())
    assert other["last_steps_m"] == [0.0, 0.3, 0.6, 0.9] and other["policy"] == "p2-other"


def test_a_policy_file_does_not_depend_on_how_its_values_were_held(tmp_path):
    # run and train-policy alone saved one model with other bytes: pickle writes a shared
    # string once and two equal ones twice, and the lock then saw a changed model
    net = init_weights(PolicyNet(4), 3, "p2")
    shared = "p2"
    a = save_policy(net, tmp_path / "a.pt", {"which": shared, "config": {"policy": shared}})
    b = save_policy(net, tmp_path / "b.pt", {"which": "p2", "config": {"policy": "".join(["p", "2"])}})
    assert a.read_bytes() == b.read_bytes()


def test_a_bad_user_model_stops_export_before_any_file(models):
    # the TorchScript file used to be written first, beside the old model's sidecar
    export("p1", paths=models, fmt="torchscript")
    before = (models.models / "export" / "p1.torchscript.pt").read_bytes()
    models.user_model.parent.mkdir(parents=True, exist_ok=True)
    models.user_model.write_text("{not json")
    net = init_weights(PolicyNet(3), 4, "p1")  # another model
    save_policy(net, models.policy_model("p1"), {"which": "p1", "actions": ["FWD", "L", "R"]})
    with pytest.raises(errors.ApproachRLError):
        export("p1", paths=models, fmt="torchscript")
    assert (models.models / "export" / "p1.torchscript.pt").read_bytes() == before


def test_exported_ranges_are_the_ones_the_policy_was_trained_with(models):
    # the ranges came from the folder's user model at export time, whatever P1 was trained on
    from approach_rl import ACTIVITIES

    trained = {a: [0.3, 1.5] if a == "PC" else [1.0, 2.0] for a in ACTIVITIES}
    net = load_policy(models.policy_model("p1"))
    save_policy(net, models.policy_model("p1"), {**net.meta, "stopping_range_m": trained})
    models.user_model.parent.mkdir(parents=True, exist_ok=True)
    models.user_model.write_text("{not json")  # not read: the file holds its ranges
    export("p1", paths=models, fmt="torchscript")
    assert json.loads((models.models / "export" / "p1.json").read_text())["stopping_ranges_m"] == trained


def test_p1_and_p2_of_two_worlds_are_not_exported_as_a_pair(models):
    from approach_rl import config

    for which, fov in (("p1", 55.0), ("p2", 90.0)):
        net = load_policy(models.policy_model(which))
        save_policy(net, models.policy_model(which), {**net.meta, "sim_config": config.to_dict(SimConfig(fov_deg=fov))})
    with pytest.raises(errors.InputError, match=r"p2.pt was trained in another world than .*p1.pt "
                                                r"\(fov_deg 55.0 against 90.0\): .*train-policy p2\)"):
        export(["p1", "p2"], paths=models, fmt="torchscript")
    assert not (models.models / "export").exists()
    export("p2", paths=models, fmt="torchscript")  # alone it says what it was trained in


def test_a_p2_trained_after_another_p1_is_warned_of(models, monkeypatch):
    from approach_rl import atomic

    module = importlib.import_module("approach_rl.policy.exporting")
    said: list[str] = []
    monkeypatch.setattr(module, "warn", said.append)
    net = load_policy(models.policy_model("p2"))
    for sha, warned in (("0" * 64, True), (atomic.sha256(models.policy_model("p1")), False)):
        save_policy(net, models.policy_model("p2"), {**net.meta, "navigator": "p1", "navigator_sha256": sha})
        said.clear()
        export(["p1", "p2"], paths=models, fmt="torchscript")
        assert any("trained on the hand-overs of another P1" in s for s in said) is warned
    assert json.loads((models.models / "export" / "p2.json").read_text())["navigator"] == "p1"


def test_an_export_cut_short_leaves_no_old_sidecar_beside_a_new_graph(models, monkeypatch):
    module = importlib.import_module("approach_rl.policy.exporting")
    export(["p1", "p2"], paths=models, fmt="torchscript")
    real = module._torchscript

    def fail_on_p2(mod, target):
        if target.name.startswith("p2"):
            raise KeyboardInterrupt  # or a full disk: any stop after P1's files
        real(mod, target)

    monkeypatch.setattr(module, "_torchscript", fail_on_p2)
    with pytest.raises(KeyboardInterrupt):
        export(["p1", "p2"], paths=models, fmt="torchscript")
    assert sorted(p.name for p in (models.models / "export").iterdir()) == ["p1.json", "p1.torchscript.pt"]


def test_a_p1_exported_alone_beside_an_older_pairs_p2_is_warned_of(models, monkeypatch):
    # retraining P1 and exporting it alone left the old P2's export beside it in silence
    from approach_rl import atomic

    module = importlib.import_module("approach_rl.policy.exporting")
    said: list[str] = []
    monkeypatch.setattr(module, "warn", said.append)
    net = load_policy(models.policy_model("p2"))
    save_policy(net, models.policy_model("p2"), {**net.meta, "navigator": "p1",
                                                 "navigator_sha256": atomic.sha256(models.policy_model("p1"))})
    export(["p1", "p2"], paths=models, fmt="torchscript")
    export("p1", paths=models, fmt="torchscript")  # the same P1: nothing to say
    assert not [s for s in said if "stays beside this export" in s]
    p1 = load_policy(models.policy_model("p1"))
    save_policy(p1, models.policy_model("p1"), {**p1.meta, "config": {"seed": 4}})  # a new P1
    export("p1", paths=models, fmt="torchscript")
    assert [s for s in said if "p2.json stays beside this export, but the P2 exported there was "
            "trained after another P1" in s], said
    said.clear()
    export("p2", paths=models, fmt="torchscript")  # and the other way round
    assert [s for s in said if "p1.json stays beside this export, but this P2 was trained after another P1" in s]


@pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")
def test_sidecar_carries_versions_limits_and_graph_hashes_and_graphs_want_rows(models):
    from approach_rl import __version__, atomic, config

    for which in ("p1", "p2"):  # files that store the world they were trained in, as training writes them
        net = load_policy(models.policy_model(which))
        save_policy(net, models.policy_model(which), {**net.meta, "sim_config": config.to_dict(SimConfig())})
    export(["p1", "p2"], paths=models, fmt="torchscript")
    out = models.models / "export"
    for name in ("p1", "p2"):
        meta = json.loads((out / f"{name}.json").read_text())
        assert meta["format"] == "approach-rl-export/1" and meta["approach_rl_version"] == __version__
        assert meta["files_sha256"] == {f"{name}.torchscript.pt": atomic.sha256(out / f"{name}.torchscript.pt")}
        assert set(meta["limits"]) == {"max_steps", "too_far_m"} and "cos(behind_limit_deg)" in meta["handover"]
        d, alpha, *_, p_couch = meta["input"]["fields"]
        assert (d["min"], d["max"]) == (0.0, SimConfig().too_far_m + SimConfig().step_m)
        assert alpha["max"] == round(np.pi, 6) and (p_couch["min"], p_couch["max"]) == (0.0, 1.0)
        graph = torch.jit.load(str(out / f"{name}.torchscript.pt"))
        with pytest.raises(Exception, match=r"expected observations of shape \(N, 12\)"):  # torch.jit.Error
            graph(torch.zeros(12))  # P1's graph took a bare vector, P2's crashed on it
        assert graph(torch.zeros(1, 12)).shape[0] == 1
