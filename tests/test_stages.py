from __future__ import annotations

from approach_rl import atomic, stages
from approach_rl.paths import Paths


def test_skip_when_unchanged_and_rerun_on_change(tmp_path):
    paths = Paths(raw=tmp_path / "raw", processed=tmp_path / "p")
    inp = tmp_path / "in.txt"
    out = tmp_path / "out.txt"
    inp.write_text("a")
    out.write_text("b")
    spec = stages.StageSpec({"k": 1}, inputs=[inp], outputs=[out])
    assert stages.status("demo", spec, paths).reason == "never run"
    stages.record("demo", spec, paths)
    assert stages.status("demo", spec, paths) == stages.StageStatus(True, "nothing changed")
    assert stages.wrote("demo", out, paths) and not stages.wrote("other", out, paths)
    inp.write_text("changed")
    assert stages.status("demo", spec, paths).reason == f"input {inp} changed"
    stages.record("demo", spec, paths)
    spec2 = stages.StageSpec({"k": 2}, inputs=[inp], outputs=[out])
    assert stages.status("demo", spec2, paths).reason == "config changed"
    out.write_text("edited")
    assert not stages.wrote("demo", out, paths)
    assert stages.status("demo", spec, paths).reason == f"output {out} changed since it was written"
    out.unlink()
    assert stages.status("demo", spec, paths).reason == f"output {out} missing"


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "x.json"
    try:
        with atomic.atomic_path(target) as tmp:
            tmp.write_text("partial")
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []
