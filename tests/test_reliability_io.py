"""Bad input and I/O failures are one line naming the file; artifacts get the umask's mode;
what killed runs left is swept by the next command (docs/reliability.md)."""

from __future__ import annotations

import errno
import io
import os
import pathlib

import pytest
from approach_rl import atomic, synth
from approach_rl.cli.main import app
from approach_rl.paths import Paths
from typer.testing import CliRunner

cli = CliRunner()
USER_MODEL = pathlib.Path("data/processed/user_model.json")


def one_line_error(res, *needles: str) -> str:
    """The command failed with exactly one line on stderr, no traceback, naming ``needles``."""
    assert res.exit_code not in (0, None), res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    assert "Traceback" not in res.output
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def test_artifacts_get_the_mode_the_umask_gives(in_tmp, umask_022):
    atomic.write_text("a.txt", "x")
    atomic.write_torch("m.pt", {"w": 1})
    with atomic.atomic_path("d/b.bin") as tmp:
        tmp.write_bytes(b"y")
    assert {p: os.stat(p).st_mode & 0o777 for p in ("a.txt", "m.pt", "d/b.bin")} == dict.fromkeys(
        ("a.txt", "m.pt", "d/b.bin"), 0o644)
    os.umask(0o027)
    atomic.write_text("a.txt", "z")
    assert os.stat("a.txt").st_mode & 0o777 == 0o640


def test_run_artifacts_are_group_readable_under_umask_022(in_tmp, umask_022):
    assert cli.invoke(app, ["derive-ranges"]).exit_code == 0
    assert os.stat(USER_MODEL).st_mode & 0o777 == 0o644


def test_read_only_folder_is_one_line(in_tmp):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders; the patched test below covers it")
    assert cli.invoke(app, ["derive-ranges"]).exit_code == 0
    USER_MODEL.parent.chmod(0o555)
    try:
        res = cli.invoke(app, ["derive-ranges", "--force"])
    finally:
        USER_MODEL.parent.chmod(0o755)
    one_line_error(res, f"cannot write {USER_MODEL}: permission denied")


def test_permission_denied_is_one_line(in_tmp, monkeypatch):
    real = os.open

    def read_only(path, flags, *a, **k):  # what creating a file in a read-only folder raises
        if os.path.basename(path).startswith(".user_model.json."):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
        return real(path, flags, *a, **k)

    monkeypatch.setattr(os, "open", read_only)
    one_line_error(cli.invoke(app, ["derive-ranges"]),
                   f"cannot write {USER_MODEL}: permission denied")
    assert not USER_MODEL.parent.exists()  # nothing half-written; the folder it made is gone too


def test_full_disk_is_one_line_and_leaves_nothing(in_tmp, monkeypatch):
    real = pathlib.Path.write_text

    def full(self, *a, **k):
        if self.name.startswith(".user_model.json."):
            real(self, "{\"half", encoding="utf-8")  # the disk filled up mid-write
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real(self, *a, **k)

    monkeypatch.setattr(pathlib.Path, "write_text", full)
    one_line_error(cli.invoke(app, ["derive-ranges"]),
                   f"cannot write {USER_MODEL}: no space left on device")
    assert not USER_MODEL.parent.exists()  # nothing half-written; the folder it made is gone too


def test_an_os_error_outside_an_artifact_names_its_file(in_tmp):
    manifest = pathlib.Path("data/raw/manifest.csv")
    manifest.mkdir(parents=True)  # a folder where a file belongs
    line = one_line_error(cli.invoke(app, ["ingest"]), str(manifest))
    assert "directory" in line


@pytest.mark.parametrize("content, expected", [
    (b"\xff\xfe{}", "user_model.json: expected UTF-8 JSON, got byte 0xff at offset 0"),
    (b"{\"activities\": ", "user_model.json:1: expected JSON"),
    (b"[1, 2]", "user_model.json: expected an 'activities' table"),
])
def test_unreadable_user_model_is_one_line(in_tmp, content, expected):
    USER_MODEL.parent.mkdir(parents=True)
    USER_MODEL.write_bytes(content)
    one_line_error(cli.invoke(app, ["train-policy", "p1"]), expected)


OURS = [
    "data/raw/.synth-k2j4h6g8/wearable/P01/ACC.csv",  # synth's scratch, killed mid-write
    "data/raw/.manifest.csv.a1b2c3d4.tmp",
    "data/processed/.wearable.h5.0f0f0f0f.tmp",
    "models/.p1.pt.x_y1z2w3.tmp",
    "models/export/.p1.onnx.12345678.tmp",
    "reports/figures/.fig4.png.abcdefgh.tmp",
]
NOT_OURS = [
    "data/raw/.synth-notes/readme.txt",  # a user's folder, not mkdtemp's name
    "data/raw/wearable/.ACC.csv.abcdefgh.tmp",  # inside the user's raw data: never touched
    "reports/keep.tmp",
    "reports/.fig4.png.tmp",
    "reports/.fig4.png.ABCDEFGH.tmp",
]


def test_next_command_sweeps_only_our_leftovers(in_tmp):
    for rel in OURS + NOT_OURS:
        (in_tmp / rel).parent.mkdir(parents=True, exist_ok=True)
        (in_tmp / rel).write_text("left by a killed run")
    assert cli.invoke(app, ["derive-ranges"]).exit_code == 0
    assert [r for r in OURS if (in_tmp / r).exists()] == []
    assert not (in_tmp / "data/raw/.synth-k2j4h6g8").exists()
    assert [r for r in NOT_OURS if not (in_tmp / r).exists()] == []


@pytest.mark.parametrize("rel", ["data/raw/wearable/mine/ACC.csv", "data/raw/camera/c1/f_000000000000_keypoints.json",
                                 "data/raw/disengagement.csv"])
def test_recordings_without_a_manifest_yet_are_the_users_and_kept(in_tmp, rel):
    """A user copying recordings in before writing manifest.csv: synth must not replace them."""
    mine = in_tmp / rel
    mine.parent.mkdir(parents=True)
    mine.write_text("my recording")
    top = Paths().raw / pathlib.Path(rel).relative_to("data/raw").parts[0]
    assert synth.STAGE.left_out(Paths()) == f"{top} holds your own data"
    res = cli.invoke(app, ["synth", "--participants", "1", "--minutes", "0.6"])
    one_line_error(res, f"{top}: expected a folder written by `approach-rl synth`")
    assert mine.read_text() == "my recording" and not (in_tmp / "data/raw/manifest.csv").exists()
    run = cli.invoke(app, ["run", "--quick", "--until", "synth"])
    assert run.exit_code == 0 and "ingest" not in run.output, run.output  # --until ends it there
    assert "your own" in run.output and mine.read_text() == "my recording"


def test_a_manifest_copied_over_the_demo_is_the_users_and_kept(in_tmp):
    assert cli.invoke(app, ["synth", "--participants", "1", "--minutes", "0.6"]).exit_code == 0
    manifest = in_tmp / "data/raw/manifest.csv"
    mine = manifest.read_text().splitlines()[:3]
    manifest.write_text("\n".join(mine) + "\n")  # the user's own, beside synth's marker
    assert synth.STAGE.left_out(Paths()) == f"{Paths().manifest} holds your own data"
    res = cli.invoke(app, ["synth", "--participants", "1", "--minutes", "0.6", "--force"])
    one_line_error(res, "manifest.csv: expected a folder written by `approach-rl synth`")
    assert manifest.read_text().splitlines() == mine


def test_a_symlink_at_the_lock_is_refused_not_followed(in_tmp):
    """A project from someone else with its folder lock linked to a file of the user's: taking
    the lock would truncate that file."""
    victim = in_tmp / "victim.txt"
    victim.write_text("my notes\n")
    processed = in_tmp / "data" / "processed"
    processed.mkdir(parents=True)
    os.symlink(victim, processed / ".approach-rl.lock")
    res = cli.invoke(app, ["derive-ranges"])
    one_line_error(res, ".approach-rl.lock: expected a file approach-rl writes, got a symbolic link")
    assert victim.read_text() == "my notes\n"


def test_a_failed_stage_leaves_no_half_done_progress_bar_before_its_error(tmp_path):
    # in a log (not a terminal) the bar's last frame, "ingest: reading ... 13/52", was printed
    # just before the one-line error, with a blank line after it
    from approach_rl import console

    out = io.StringIO()
    saved = console.console
    console.console = console.Console(file=out, emoji=False)
    try:
        with pytest.raises(ValueError, match="boom"):
            with console.progress() as bar:
                bar.update(bar.add_task("ingest: reading", total=3, status=""), advance=1)
                raise ValueError("boom")
        assert out.getvalue() == ""
        with console.progress() as bar:  # a finished one still leaves its line in the log
            bar.update(bar.add_task("ingest: reading", total=3, status=""), advance=3)
        assert "ingest: reading" in out.getvalue() and "3/3" in out.getvalue()
    finally:
        console.console = saved
