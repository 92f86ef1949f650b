from __future__ import annotations

from approach_rl import atomic, stages
from approach_rl.paths import Paths


def test_skip_when_unchanged_and_rerun_on_change(tmp_path, capsys):
    paths = Paths(raw=tmp_path / "raw", processed=tmp_path / "p")
    inp = tmp_path / "in.txt"
    out = tmp_path / "out.txt"
    inp.write_text("a")
    out.write_text("b")
    spec = stages.StageSpec("demo", {"k": 1}, inputs=[inp], outputs=[out])
    assert stages.status(spec, paths).reason == "never run"
    stages.record(spec, paths)
    assert stages.up_to_date(spec, paths)
    assert "demo: up to date (nothing changed)" in capsys.readouterr().out
    assert not stages.up_to_date(spec, paths, force=True)
    inp.write_text("changed")
    assert stages.status(spec, paths).reason.startswith("input")
    stages.record(spec, paths)
    spec2 = stages.StageSpec("demo", {"k": 2}, inputs=[inp], outputs=[out])
    assert stages.status(spec2, paths).reason == "config changed"
    out.unlink()
    assert "missing" in stages.status(spec, paths).reason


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
