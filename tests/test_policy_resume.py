"""--resume after SIGKILL ends with the same model as an uninterrupted run (real processes)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from approach_rl.sim.user_model import UserModel

TOML = "[policy.p1]\nepisodes = 7680\nepisodes_per_update = 256\ntest_episodes = 100\ncheckpoint_every_updates = 1\nnum_threads = 1\n"
CMD = [sys.executable, "-m", "approach_rl.cli.main", "-q", "train-policy", "p1"]


def _project(root: Path) -> Path:
    root.mkdir()
    UserModel.paper().save(root / "data" / "processed" / "user_model.json")
    (root / "approach-rl.toml").write_text(TOML)
    return root


@pytest.mark.slow
def test_resume_after_sigkill_equals_uninterrupted(tmp_path):
    whole = _project(tmp_path / "whole")
    subprocess.run(CMD, cwd=whole, check=True, timeout=600)

    killed = _project(tmp_path / "killed")
    ckpt = killed / "models" / "checkpoints" / "p1_seed0.ckpt"
    proc = subprocess.Popen(CMD, cwd=killed)
    deadline = time.monotonic() + 300
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    # the first checkpoint lands after update 1 of 30: killing now leaves most of the run to do
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL, "the run ended before the kill"
    assert not (killed / "models" / "p1.pt").exists()
    subprocess.run(CMD + ["--resume"], cwd=killed, check=True, timeout=600)

    a = torch.load(whole / "models" / "p1.pt", weights_only=True)
    b = torch.load(killed / "models" / "p1.pt", weights_only=True)
    assert all(torch.equal(a["state_dict"][k], b["state_dict"][k]) for k in a["state_dict"])
    assert a["test"] == b["test"]
    curves = "reports/policy/p1_curves.csv"
    assert (whole / curves).read_text() == (killed / curves).read_text()
