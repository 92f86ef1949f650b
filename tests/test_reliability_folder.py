"""One run per folder, kill and corruption: what docs/reliability.md promises, end to end.

The module's project comes from two ``run --quick`` started at the same moment in one folder;
the other tests work on copies of it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import tomli_w
from approach_rl import runner, settings
from approach_rl.cli.main import app
from conftest import CLI_CMD, copy_project, subprocess_env
from typer.testing import CliRunner

# conftest's quick_race is built once only if every test using it runs on one xdist worker
# (make test uses --dist loadgroup).
pytestmark = pytest.mark.xdist_group("quick_project")

cli = CliRunner()
LOCK = Path("data/processed/approach-rl.lock.json")
HOLD = """
import sys
from approach_rl import stages
from approach_rl.paths import Paths
with stages.folder_lock(Paths()):
    print("held", flush=True)
    sys.stdin.readline()
"""
LATE_LINE = """
import fcntl, sys, time
from pathlib import Path
f = open(Path("data/processed/.approach-rl.lock"), "a+")
fcntl.flock(f, fcntl.LOCK_EX)
print("locked", flush=True)  # the holder's line is not written yet: a run starting now meets it empty
time.sleep(0.2)
f.write("pid 4242 (approach-rl run)\\n")
f.flush()
sys.stdin.readline()
"""
CONCURRENT_RECORDS = """
import sys
from approach_rl import runner, stages
from approach_rl.settings import Settings
stages.WAIT = True
for i in range(100):
    stage = stages.Stage(f"{sys.argv[1]}-{i}", lambda s, p: stages.StageSpec({}), lambda s, p: None)
    runner.run_stage(stage, Settings(), force=True)
"""


@pytest.fixture
def project(quick_race, tmp_path, monkeypatch):
    """A copy of the finished project, as the current directory."""
    monkeypatch.chdir(copy_project(quick_race[0] / "p", tmp_path / "p"))
    return tmp_path / "p"


@pytest.fixture(scope="module")
def status_copy(quick_race, tmp_path_factory):
    """One copy for the tests that only corrupt the lock and read ``status`` (which writes
    nothing): each puts the lock back, so six cases cost one copy, not six."""
    return copy_project(quick_race[0] / "p", tmp_path_factory.mktemp("status") / "p")


def _holder(folder: Path) -> subprocess.Popen:
    """A process holding ``folder`` until a line arrives on its stdin."""
    proc = subprocess.Popen([sys.executable, "-c", HOLD], cwd=folder, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def _files(root: Path, rel: str) -> dict[str, bytes]:
    """Every file under ``root/rel`` (or that file) by its path: the bytes a run wrote there."""
    top = root / rel
    return {str(p.relative_to(root)): p.read_bytes()
            for p in ([top] if top.is_file() else sorted(top.rglob("*"))) if p.is_file()}


@pytest.mark.slow
def test_two_runs_at_once_one_runs_the_other_says_busy(quick_race, monkeypatch):
    root, done = quick_race
    assert sorted(rc for rc, _, _ in done) == [0, 75], done
    _, _, err = next(d for d in done if d[0] == 75)
    assert err.strip().count("\n") == 0 and "Traceback" not in err, err
    assert err.startswith("error: data/processed is busy: pid ") and "run --quick" in err
    lock = json.loads((root / "p" / LOCK).read_text())
    assert len(lock) == len(runner.STAGES)
    monkeypatch.chdir(root / "p")
    assert all(s.up_to_date for s in runner.status(settings.load(quick=True)))


@pytest.mark.slow
def test_quick_keeps_nothing_in_the_system_temp_dir(quick_race):
    root, _ = quick_race
    # torch creates its (empty) compiler cache folder there on import of an optimizer
    assert [p.name for p in (root / "systmp").iterdir() if not p.name.startswith("torchinductor_")] == []
    assert [p for p in (root / "p").rglob("*") if p.name.endswith(".tmp") or ".synth-" in p.name] == []


def test_records_from_two_processes_are_all_kept(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-c", CONCURRENT_RECORDS, tag], cwd=tmp_path)
             for tag in ("a", "b")]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    assert len(json.loads((tmp_path / LOCK).read_text())) == 200


def test_busy_folder_refuses_in_one_line_or_waits(tmp_path, monkeypatch):
    leftover = tmp_path / "data/processed/.user_model.json.abcdefgh.tmp"
    holder = _holder(tmp_path)
    leftover.write_text("the holder's write in progress")
    monkeypatch.chdir(tmp_path)
    busy = cli.invoke(app, ["derive-ranges"])
    assert busy.exit_code == 75 and busy.stderr.count("\n") == 1, busy.output
    assert busy.stderr.startswith("error: data/processed is busy: pid ")
    assert leftover.exists(), "swept a file while another process held the folder"
    waiting = subprocess.Popen(CLI_CMD + ["--wait", "derive-ranges"], cwd=tmp_path,
                               env=subprocess_env(tmp_path), stderr=subprocess.PIPE, text=True)
    assert "is busy: waiting for pid" in waiting.stderr.readline()
    assert not (tmp_path / "data/processed/user_model.json").exists()
    holder.communicate("done\n")
    assert waiting.wait(timeout=120) == 0 and holder.returncode == 0
    assert (tmp_path / "data/processed/user_model.json").exists()
    assert not leftover.exists()  # swept once the holder was gone


def test_a_command_that_fails_in_a_new_folder_leaves_no_folders_behind(tmp_path, monkeypatch):
    # it used to leave data/processed/.approach-rl.lock in whatever folder the typo ran in
    (tmp_path / "mine.txt").write_text("the user's")
    monkeypatch.chdir(tmp_path)
    failed = cli.invoke(app, ["train-ar"])
    assert failed.exit_code != 0 and "run `approach-rl ingest` first" in failed.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]


def test_a_waiting_command_locks_again_when_a_new_folders_holder_removed_the_file(tmp_path):
    holder = _holder(tmp_path)  # data/processed is new and holds nothing but the lock
    waiting = subprocess.Popen(CLI_CMD + ["--wait", "derive-ranges"], cwd=tmp_path,
                               env=subprocess_env(tmp_path), stderr=subprocess.PIPE, text=True)
    assert "is busy: waiting for pid" in waiting.stderr.readline()
    holder.communicate("done\n")  # it unlinks the lock the other is waiting on, and the folders
    assert waiting.wait(timeout=120) == 0, waiting.stderr.read()
    # the waiter held the lock at the path, not the unlinked file: its own run kept the folder
    assert (tmp_path / "data/processed/user_model.json").exists()
    assert (tmp_path / "data/processed/.approach-rl.lock").read_text().startswith("pid ")


def test_busy_names_a_holder_that_writes_its_line_just_after_locking(tmp_path, monkeypatch):
    (tmp_path / "data/processed").mkdir(parents=True)
    holder = subprocess.Popen([sys.executable, "-c", LATE_LINE], cwd=tmp_path, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "locked"
    monkeypatch.chdir(tmp_path)
    busy = cli.invoke(app, ["derive-ranges"])
    holder.communicate("done\n")
    assert busy.exit_code == 75, busy.output
    assert busy.stderr.startswith("error: data/processed is busy: pid 4242 (approach-rl run) is using it")


@pytest.mark.slow
@pytest.mark.parametrize("lock", [
    b"[]",
    b'{"synth": []}',
    b'{"synth": {"outputs": ["x"]}}',
    b"\xff\xfe",
    "truncated",
    None,  # deleted
])
def test_unparsable_lock_is_reported_and_the_stages_rerun(status_copy, quick_race, monkeypatch, lock):
    monkeypatch.chdir(status_copy)
    text = LOCK.read_bytes()
    try:
        if lock is None:
            LOCK.unlink()
        else:
            LOCK.write_bytes(text[: len(text) // 2] if lock == "truncated" else lock)
        res = cli.invoke(app, ["status", "--quick"])
    finally:
        LOCK.write_bytes(text)
    assert res.exit_code == 0 and "Traceback" not in res.output, res.output
    warnings = [line for line in res.output.splitlines() if line.startswith("warning:")]
    if lock is not None:
        assert warnings == [f"warning: {LOCK}: " + warnings[0].split(": ", 2)[2]], res.output
        assert "every stage re-runs" in warnings[0]
    assert "your own data" not in res.output  # the demo is still taken for the demo
    assert "would run: synth, ingest, train-ar, derive-ranges" in " ".join(res.output.split())
    # status wrote nothing, so the next case starts from the finished project again
    assert _files(status_copy, "data/processed") == _files(quick_race[0] / "p", "data/processed")


@pytest.mark.slow
def test_after_a_truncated_lock_the_rerun_gives_the_same_bytes(project, quick_race):
    LOCK.write_bytes(LOCK.read_bytes()[:100])
    assert runner.run(settings.load(quick=True), until="ingest").ran == ["synth", "ingest"]
    for rel in ("data/raw", "data/processed/wearable.h5", "data/processed/camera.h5"):
        assert _files(project, rel) == _files(quick_race[0] / "p", rel)
    assert set(json.loads(LOCK.read_text())) == {"synth", "ingest"}


@pytest.mark.slow
def test_sigkill_mid_synth_then_rerun_sweeps_and_matches(tmp_path, quick_race):
    env = subprocess_env(tmp_path)
    proc = subprocess.Popen(CLI_CMD + ["run", "--quick", "--until", "synth"], cwd=tmp_path, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not list((tmp_path / "data/raw").glob(".synth-*/wearable/P02")):
        assert proc.poll() is None and time.monotonic() < deadline, "synth ended before the kill"
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert list((tmp_path / "data/raw").glob(".synth-*")), "killed after synth's scratch was gone"
    assert not (tmp_path / "data/raw/manifest.csv").exists()
    subprocess.run(CLI_CMD + ["run", "--quick", "--until", "synth"], cwd=tmp_path, env=env, check=True,
                   capture_output=True, timeout=600)
    assert not list((tmp_path / "data/raw").glob(".synth-*"))
    assert _files(tmp_path, "data/raw") == _files(quick_race[0] / "p", "data/raw")


@pytest.mark.slow
def test_read_only_reports_is_one_line(project, monkeypatch):
    real = os.open

    def read_only(path, flags, *a, **k):  # root ignores chmod: refuse as a read-only folder does
        if str(path).startswith("reports") and flags & os.O_CREAT:
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, flags, *a, **k)

    if os.geteuid() == 0:
        monkeypatch.setattr(os, "open", read_only)
    else:
        for d in [project / "reports", *(p for p in (project / "reports").rglob("*") if p.is_dir())]:
            d.chmod(0o555)
    # run --quick's P2 settings, so the other reading's P2 is up to date and evaluate itself
    # is what meets the read-only folder
    (project / "approach-rl.toml").write_text(tomli_w.dumps({"policy": {"p2": settings.QUICK["policy"]["p2"]}}))
    before = _files(project, "reports")
    try:
        res = cli.invoke(app, ["evaluate", "--force", "-n", "200"])
    finally:
        for d in [project / "reports", *(p for p in (project / "reports").rglob("*") if p.is_dir())]:
            d.chmod(0o755)
    assert res.exit_code == 1 and isinstance(res.exception, (SystemExit, type(None)))
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.output, res.output
    assert lines[0].startswith("error: cannot write reports/") and lines[0].endswith(
        ": permission denied"), lines[0]
    assert _files(project, "reports") == before
