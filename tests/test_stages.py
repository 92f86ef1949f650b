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
    assert stages.status("demo", spec2, paths).reason == "config changed: k 1 -> 2"
    spec3 = stages.StageSpec({"k": 2, "t": {"new": [1, 2]}}, inputs=[inp], outputs=[out])
    assert stages.status("demo", spec3, paths).reason == "config changed: k 1 -> 2, t.new added ([1, 2])"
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


def test_folder_hash_is_remembered_by_its_files_stats_and_handed_on(tmp_path):
    import os
    import time

    from approach_rl import stages

    folder = tmp_path / "raw"
    (folder / "a b").mkdir(parents=True)
    (folder / "a b" / "x.json").write_text("1")
    (folder / "a").mkdir()
    (folder / "a" / "y.json").write_text("2")
    old = time.time() - 60  # older than the two seconds a fresh file is not memoised
    for f in folder.rglob("*.json"):
        os.utime(f, (old, old))
    first = stages.file_hash(folder)
    # the same digest rglob's order gave: names by component, "a/y.json" before "a b/x.json"
    import hashlib

    h = hashlib.blake2b(digest_size=16)
    for rel in ("a/y.json", "a b/x.json"):
        h.update(rel.encode() + b"\0" + stages.file_hash(folder / rel).encode())
    assert first == h.hexdigest()
    known = stages.folder_memo()
    assert first in known.values()
    # a changed file changes its stats, so the remembered hash no longer matches
    (folder / "a" / "y.json").write_text("3")
    os.utime(folder / "a" / "y.json", (old + 1, old + 1))
    assert stages.file_hash(folder) != first
    # entries learned from elsewhere only match folders with exactly those stats
    stages.learn_folder_memo({"not-a-signature": "0" * 32})
    assert stages.file_hash(folder) != "0" * 32


def test_a_pinned_hash_is_trusted_only_inside_the_block(tmp_path):
    folder = tmp_path / "raw"
    (folder / "a").mkdir(parents=True)
    (folder / "a" / "x.json").write_text("1")
    real = stages.file_hash(folder)
    with stages.pinned({str(folder): "f" * 32}):
        assert stages.file_hash(folder) == "f" * 32  # not walked: the sweep's parent did that
        assert stages.file_hash(folder / "a") != "f" * 32  # by path: a subfolder is hashed
        with stages.pinned({str(folder / "a" / "x.json"): "d" * 32}):
            assert stages.file_hash(folder / "a" / "x.json") == "d" * 32
        with stages.pinned({str(tmp_path / "other"): "e" * 32}):
            assert stages.file_hash(folder) == "f" * 32
    assert stages.file_hash(folder) == real


def test_deferred_execute_steps_keep_the_stages_hashable_and_name_their_modules():
    from approach_rl import runner

    assert len({hash(s) for s in runner.STAGES}) == len(runner.STAGES)
    assert stages.execute_modules(runner.STAGES) == (
        "approach_rl.ar.run", "approach_rl.policy.training", "approach_rl.evaluate.run")


def test_cpu_and_auto_are_one_train_ar_on_a_machine_without_cuda(tmp_path, monkeypatch):
    # README's `train-ar --device cpu`, then `run` (auto), trained the recognizers twice
    from dataclasses import replace

    from approach_rl import settings
    from approach_rl.ar import stage as ar_stage
    from approach_rl.paths import Paths

    p = Paths(raw=tmp_path / "raw", processed=tmp_path / "processed")
    cfg = settings.load(quick=True)
    on = {d: replace(cfg, ar=replace(cfg.ar, device=d)) for d in ("cpu", "auto", "cuda")}
    monkeypatch.setattr(ar_stage, "DEVICES", tmp_path)  # a /dev with no nvidia node
    conf = {d: ar_stage.spec(c, p).config for d, c in on.items()}
    assert conf["cpu"] == conf["auto"] != conf["cuda"]
    for node in ("nvidia0", "dxg", "kfd"):  # a GPU torch may see: cpu is then its own setting
        (tmp_path / node).touch()
        assert ar_stage.spec(on["cpu"], p).config != ar_stage.spec(on["auto"], p).config, node
        (tmp_path / node).unlink()


def test_status_names_a_changed_setting_as_the_config_file_does():
    from approach_rl.stages import config_changes

    old = {"policy": {"episodes": 8192, "lr": 0.01}, "seeds": 1}
    new = {"policy": {"episodes": 180000, "lr": 0.01}, "seeds": 1}
    assert config_changes(old, new, shown_as={"policy": "policy.p1"}) == "policy.p1.episodes 8192 -> 180000"
    # a table edit adds its unset fields as null: the value set is what is shown
    old = {"user_model": {}}
    new = {"user_model": {"Coffee": {"near": [0.3, 0.8], "far": None, "stopping_range_m": None}}}
    assert config_changes(old, new, table="sim") == "sim.user_model.Coffee.near added ([0.3, 0.8])"
    assert config_changes({"a": {}}, {"a": {"b": None}}) == "a.b added (null)"  # nothing else changed
