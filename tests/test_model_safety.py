"""A model file from someone else is data: loading it on any path never runs code."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from approach_rl.cli.main import app
from typer.testing import CliRunner

runner = CliRunner()


class _Payload:
    """Unpickling this calls ``open(marker, "w")``: the marker file appears iff code ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def _crafted(path: Path, marker: Path, **fields) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format": "approach-rl-policy/1", "payload": _Payload(marker), **fields}, path)



def _check(result, marker: Path, path: Path) -> None:
    assert not marker.exists(), "loading the crafted file ran code"
    assert result.exit_code != 0
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert str(path) in result.output and "Traceback" not in result.output


def test_the_payload_does_run_code_when_unpickled_unsafely(tmp_path):
    marker = tmp_path / "marker"
    _crafted(tmp_path / "p1.pt", marker)
    torch.load(tmp_path / "p1.pt", weights_only=False)  # what the old loader did
    assert marker.exists()


@pytest.mark.parametrize("args", [
    ["evaluate", "--episodes", "20"],
    ["export", "p1", "--out", "robot"],
    ["train-policy", "p2", "--navigator", "p1", "--episodes", "256"],
])
def test_crafted_policy_runs_no_code(paper_project, args):
    marker = paper_project.models.resolve().parent / "marker"
    for which in ("p1", "p2"):
        _crafted(paper_project.policy_model(which), marker)
    result = runner.invoke(app, args)
    _check(result, marker, paper_project.policy_model("p1"))


def test_crafted_checkpoint_runs_no_code_on_resume(paper_project):
    marker = paper_project.models.resolve().parent / "marker"
    ckpt = paper_project.models / "checkpoints" / "p1_seed0.ckpt"
    _crafted(ckpt, marker, fingerprint="anything")
    result = runner.invoke(app, ["train-policy", "p1", "--resume", "--episodes", "256"])
    _check(result, marker, ckpt)


def test_crafted_recognizer_runs_no_code(tmp_path):
    from approach_rl import errors
    from approach_rl.ar.model import load_recognizer

    marker = tmp_path / "marker"
    _crafted(tmp_path / "ar_wearable.pt", marker)
    with pytest.raises(errors.InputError, match="ar_wearable.pt"):
        load_recognizer(tmp_path / "ar_wearable.pt")
    assert not marker.exists()


def test_a_policy_for_other_outputs_or_with_damaged_weights_is_one_line(tmp_path):
    from approach_rl.errors import InputError
    from approach_rl.policy.net import PolicyNet, action_names, load_policy, save_policy
    from approach_rl.sim.config import SimConfig

    four = action_names("p2", SimConfig())
    path = save_policy(PolicyNet(4), tmp_path / "p2.pt", {"which": "p2", "actions": list(four)})
    assert load_policy(path, four).n_actions == 4
    three = action_names("p2", SimConfig(last_steps_m=(0.0, 0.3, 0.6)))
    with pytest.raises(InputError, match=r"p2.pt: expected a policy for last_step_0.0m, last_step_0.3m, "
                                         r"last_step_0.6m, got one for .*last_step_0.9m.*train-policy p2"):
        load_policy(path, three)
    p1 = save_policy(PolicyNet(3), tmp_path / "p1.pt", {"which": "p1", "actions": ["FWD", "L", "R"]})
    with pytest.raises(InputError, match="got one for FWD, L, R"):
        load_policy(p1, four)
    for name, command in (("p2_other.pt", "train-policy p2-other"), ("p2_seed2.pt", "train-policy p2 --seeds 3")):
        (tmp_path / name).write_bytes(p1.read_bytes())
        with pytest.raises(InputError, match=f"run approach-rl {command}$"):
            load_policy(tmp_path / name, four)
    blob = torch.load(path, weights_only=True)
    blob["n_actions"] = 3  # weights of four outputs under a header of three
    torch.save(blob, tmp_path / "bad.pt")
    with pytest.raises(InputError, match=r"bad.pt: expected 3 action names for 3 outputs, got \['last_step"):
        load_policy(tmp_path / "bad.pt")
    blob["actions"] = blob["actions"][:3]
    torch.save(blob, tmp_path / "bad.pt")
    with pytest.raises(InputError, match=r"bad.pt: expected weights for 3 outputs, got weights of another shape"):
        load_policy(tmp_path / "bad.pt")


def test_a_foreign_or_truncated_model_file_says_which(tmp_path):
    # torch's own errors were a bare KeyError ("101") for a text file, errno 22 for a cut one
    from approach_rl import atomic
    from approach_rl.errors import InputError

    text = tmp_path / "text.pt"
    text.write_text("hello\n")
    with pytest.raises(InputError, match=r"text.pt: expected a policy; it is not a file torch.save wrote"):
        atomic.read_torch(text, "a policy")
    whole = tmp_path / "whole.pt"
    torch.save({"w": torch.zeros(3)}, whole)
    cut = tmp_path / "cut.pt"
    cut.write_bytes(whole.read_bytes()[:200])
    with pytest.raises(InputError, match=r"cut.pt: expected a policy; cannot load it: the archive is truncated"):
        atomic.read_torch(cut, "a policy")


@pytest.mark.parametrize("cut", [10, 200, 2000])
def test_a_policy_file_cut_anywhere_is_called_truncated(tmp_path, cut):
    # a cut near the end gave torch's bare "[Errno 22] Invalid argument"
    from approach_rl.errors import InputError
    from approach_rl.policy.net import PolicyNet, load_policy, save_policy

    whole = save_policy(PolicyNet(3), tmp_path / "whole.pt", {"which": "p1", "actions": ["FWD", "L", "R"]})
    data = whole.read_bytes()
    (tmp_path / "p1.pt").write_bytes(data[:len(data) - cut])
    with pytest.raises(InputError, match=r"p1.pt: expected a policy saved by `approach-rl train-policy`; "
                                         r"cannot load it: the archive is truncated or damaged"):
        load_policy(tmp_path / "p1.pt")


@pytest.mark.parametrize("edit", [
    {"n_actions": "three"}, {"n_actions": True}, {"n_actions": None}, {"log_proba_floor": float("nan")},
    {"log_proba_floor": "x"}, {"sim_config": [1, 2]}, {"obs_fields": ["p_PC"] * 12}, {"obs_size": 13}])
def test_a_hand_edited_policy_file_is_one_line_not_a_traceback(tmp_path, edit):
    # each of these gave a KeyError / ValueError / AttributeError traceback, or (a NaN log
    # floor) a net whose every output is NaN, exported without a word
    from approach_rl.errors import InputError
    from approach_rl.policy.net import PolicyNet, load_policy, save_policy

    path = save_policy(PolicyNet(3), tmp_path / "p1.pt", {"which": "p1", "actions": ["FWD", "L", "R"]})
    blob = torch.load(path, weights_only=True)
    blob.update(edit)
    torch.save({k: v for k, v in blob.items() if v is not None}, path)
    with pytest.raises(InputError, match=r"p1.pt: expected .*; the file is damaged or was edited by hand: "
                                         r"run approach-rl train-policy p1$"):
        load_policy(path)


def test_a_missing_other_reading_names_its_own_command(tmp_path):
    from approach_rl.errors import ApproachRLError
    from approach_rl.policy.net import load_policy

    with pytest.raises(ApproachRLError, match="p2_other.pt not found.*train-policy p2-other"):
        load_policy(tmp_path / "p2_other.pt")
