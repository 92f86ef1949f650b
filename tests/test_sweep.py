"""approach-rl sweep: the grid, sharing stages by content hash, failures, re-runs, summaries."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _fake_episodes import fake_episodes
from approach_rl import executors, runner, settings
from approach_rl.cli.main import app
from approach_rl.errors import ApproachRLError, ConfigError, InputError
from approach_rl.evaluate import tables
from approach_rl.sweep import grid, summary
from approach_rl.sweep.run import prepare, resolve, run_sweep
from approach_rl.sweep.store import Store
from approach_rl.sweep.variant import CONFIG, RESULT, run_variant, variant_paths
from typer.testing import CliRunner

# The module-scoped fixture below is built once only if every test here runs on one
# xdist worker (make test uses --dist loadgroup).
pytestmark = pytest.mark.xdist_group("test_sweep")

# smaller than --quick: the data, recognizers and P1 of every test here take seconds
TINY = """
[synth]
participants = 2
minutes = 1.0
camera_clip_fraction = 0.25
[ar]
epochs_max = 1
patience_epochs = 1
folds = 2
split_kinds = ["grouped"]
batch_size = 256
[policy.p1]
episodes = 1024
episodes_per_update = 256
epsilon_decay_episodes = 512
test_episodes = 100
stop_min_episodes = 0
checkpoint_every_updates = 0
"""
P1 = "train-policy p1"


def test_grid_product_ids_and_values():
    axes = grid.parse_sets(["sim.r2_form=literal,product", "sim.p2_failure_reward=0,-1,-10.5",
                            "sim.start_gap_m=[0.5, 1.0],[0.2, 0.4]"])
    assert axes["sim.p2_failure_reward"] == [0, -1, -10.5]
    assert axes["sim.start_gap_m"] == [[0.5, 1.0], [0.2, 0.4]]
    vs = grid.variants(axes, seeds=3)
    assert len(vs) == 2 * 3 * 2 * 3
    assert len({v.id for v in vs}) == len(vs)
    # the id is the content, not the order the keys were given in
    a = grid.Variant({"sim.r2_form": "literal", "sim.p2_failure_reward": 0}, 1)
    b = grid.Variant({"sim.p2_failure_reward": 0, "sim.r2_form": "literal"}, 1)
    assert a.id == b.id and a.id.startswith("p2_failure_reward-0_r2_form-literal_s1-")
    for bad in ("r2_form=literal", "ingest.max_gap_s=,", ".max_gap_s=1", "sim.=1", "sim.r2_form"):
        with pytest.raises(ConfigError, match="expected TABLE.KEY=V1,V2"):
            grid.parse_sets([bad])


def test_a_bad_value_in_one_variant_leaves_no_variant_folder(tmp_path):
    vs = grid.variants(grid.parse_sets(["sim.p2_failure_reward=-1,abc"]), seeds=1)
    with pytest.raises(ConfigError, match="p2_failure_reward"):
        prepare("s", vs, tmp_path, None, quick=True)
    assert not (tmp_path / "s").exists()


def test_cases_go_together_times_the_grid(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[[cases]]\n"sim.r2_form" = "product"\n"sim.p2_failure_reward" = 0.0\n'
                    '[[cases]]\n"sim.r2_form" = "literal"\n"sim.p2_failure_reward" = -10.0\n'
                    '[grid]\n"sim.start" = ["constrained", "room"]\n')
    opts, axes = grid.read_spec(spec)
    vs = grid.variants(axes, 2, opts["cases"])
    assert len(vs) == 2 * 2 * 2
    assert {(v.overrides["sim.r2_form"], v.overrides["sim.p2_failure_reward"]) for v in vs} == {
        ("product", 0.0), ("literal", -10.0)}
    spec.write_text('[[cases]]\n"sim.start" = "room"\n[grid]\n"sim.start" = ["constrained"]\n')
    with pytest.raises(ConfigError, match="not also in"):
        grid.read_spec(spec)


def test_the_paper_readings_study_resolves_every_variant():
    opts, axes = grid.read_spec(grid.study_path("paper-readings"))
    vs = grid.variants(axes, opts["seeds"], opts["cases"])
    assert len(vs) == 4 * 2 * 2 * 3
    for v in vs:  # every case's failure reward is valid under its form
        resolve(v, None, quick=False)
    with pytest.raises(ConfigError, match="paper-readings"):
        grid.study_path("nope")


def test_spec_file_and_seeds(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[sweep]\nname = "x"\nseeds = 2\n[grid]\n"sim.r2_form" = ["literal", "product"]\n')
    opts, axes = grid.read_spec(spec)
    assert opts == {"name": "x", "seeds": 2} and axes == {"sim.r2_form": ["literal", "product"]}
    v = grid.Variant({"sim.r2_form": "product"}, 2)
    cfg = resolve(v, None, quick=True)
    base = settings.load(None, quick=True)
    # a sweep seed moves the policy seeds only: data, recognizers and test episodes are shared
    assert (cfg.policy.p1.seed, cfg.policy.p2.seed) == (base.policy.p1.seed + 2, base.policy.p2.seed + 2)
    assert (cfg.synth, cfg.ar, cfg.evaluate) == (base.synth, base.ar, base.evaluate)
    assert cfg.sim == dataclasses.replace(base.sim, r2_form="product")


@pytest.mark.parametrize("line, message", [
    ('quick = "false"', 'quick = "false": expected true or false'),  # bool("false") ran a quick sweep
    ("seeds = 2.7", "seeds = 2.7: expected an integer >= 1"),  # int(2.7) ran 2 seeds
    ("seeds = 0", "seeds = 0: expected an integer >= 1"),
    ('workers = "2"', 'workers = "2": expected an integer >= 0'),
    ("name = 5", "name = 5: expected a folder name"),
    ("config = 5", "config = 5: expected a path"),
])
def test_spec_values_of_the_wrong_type_are_refused(tmp_path, line, message):
    spec = tmp_path / "s.toml"
    spec.write_text(f'[sweep]\n{line}\n[grid]\n"sim.r2_form" = ["literal", "product"]\n')
    with pytest.raises(ConfigError, match=re.escape(f"[sweep] {message}")):
        grid.read_spec(spec)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """One runs/ folder for the module: later sweeps link the first one's data and recognizers."""
    d = tmp_path_factory.mktemp("sweep")
    (d / "tiny.toml").write_text(TINY)
    return d


@pytest.fixture(scope="module")
def first(root):
    cwd = os.getcwd()
    os.chdir(root)
    try:
        vs = grid.variants({"sim.r2_form": ["literal", "product"]}, seeds=2)
        res = run_sweep("first", vs, executors.Inline(run_variant), root=Path("runs"),
                        config_file=Path("tiny.toml"), until=P1, swept=["sim.r2_form"])
    finally:
        os.chdir(cwd)
    return vs, res


def _count(results, stage):
    return sum(stage in r["ran"] for r in results.values())


def test_shared_stages_run_once(root, first):
    vs, res = first
    assert not res.failed
    # 4 variants: the data and recognizers once; P1 (blind to r2_form) once per seed
    assert [_count(res.results, s) for s in ("ingest", "train-ar", "derive-ranges", P1)] == [1, 1, 1, 2]
    for v in vs:
        vdir = root / "runs" / "first" / v.id
        cfg = settings.load(vdir / CONFIG)
        assert cfg == resolve(v, root / "tiny.toml", quick=False)  # the stored config is what ran
        paths = variant_paths(vdir, root / "runs" / "_store" / next(
            p.name for p in (root / "runs" / "_store").glob("synth-*")) / "raw")
        states = {s.stage.name: s.up_to_date for s in runner.status(cfg, paths=paths)}
        assert all(states[n] for n in ("synth", "ingest", "train-ar", "derive-ranges", P1)), states
    # linked, not copied: one inode for the camera windows of all four variants
    inodes = {(root / "runs" / "first" / v.id / "data/processed/camera.h5").stat().st_ino for v in vs}
    assert len(inodes) == 1


def test_rerun_skips_finished_variants(root, first):
    vs, _ = first
    cwd = os.getcwd()
    os.chdir(root)
    try:
        res = run_sweep("first", vs, executors.Inline(run_variant), root=Path("runs"),
                        config_file=Path("tiny.toml"), until=P1, swept=["sim.r2_form"])
    finally:
        os.chdir(cwd)
    assert all(r["ran"] == [] and r["linked"] == [] for r in res.results.values())


def test_a_failing_variant_does_not_stop_the_others(root, first, monkeypatch):
    i = next(i for i, s in enumerate(runner.STAGES) if s.name == P1)
    real = runner.STAGES[i]

    def execute(cfg, paths):
        if cfg.policy.p1.lr > 0.05:
            raise ApproachRLError("injected failure")
        return real.execute(cfg, paths)

    monkeypatch.setattr(runner, "STAGES", (*runner.STAGES[:i], dataclasses.replace(real, execute=execute),
                                           *runner.STAGES[i + 1:]))
    monkeypatch.chdir(root)
    out = CliRunner().invoke(app, ["sweep", "-c", "tiny.toml", "--set", "policy.p1.lr=0.1,0.02",
                                   "--executor", "inline", "--until", P1, "--name", "fails"])
    assert out.exit_code == 1, out.output
    folders = {p.name: p for p in (root / "runs" / "fails").iterdir() if p.is_dir()}
    done = {n for n, p in folders.items() if (p / RESULT).exists()}
    assert len(folders) == 2 and len(done) == 1 and next(iter(done)).startswith("lr-0.02")
    rows = json.loads((root / "reports" / "sweep" / "fails" / "summary.json").read_text())["per_seed"]
    # --until train-policy p1: neither variant was evaluated, so neither has numbers
    assert sorted(r["status"] for r in rows) == ["failed", "not evaluated"]


def test_killed_sweep_reruns_only_unfinished_variants(root, first):
    cmd = [sys.executable, "-m", "approach_rl.cli.main", "-q", "sweep", "-c", "tiny.toml", "--set",
           "sim.r2_form=literal", "--seeds", "3", "--executor", "inline", "--until", P1,
           "--name", "killed"]
    proc = subprocess.Popen(cmd, cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    folder = root / "runs" / "killed"
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None and not any(folder.glob(f"*/{RESULT}")):
        time.sleep(0.02)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    finished = {p.parent.name for p in folder.glob(f"*/{RESULT}")}
    assert 1 <= len(finished) < 3
    subprocess.run(cmd, cwd=root, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    results = json.loads((folder / "sweep.json").read_text())["results"]
    assert len(results) == 3
    for vid, r in results.items():
        assert r["error"] is None
        assert (r["ran"] + r["linked"] == []) == (vid in finished), (vid, r)


def test_local_workers_run_variants_in_processes(root, first):
    vs, _ = first
    cwd = os.getcwd()
    os.chdir(root)
    try:
        more = grid.variants({"sim.r2_form": ["literal", "product"]}, seeds=4)
        res = run_sweep("first", more, executors.Local(run_variant, 2), root=Path("runs"),
                        config_file=Path("tiny.toml"), until=P1, swept=["sim.r2_form"])
    finally:
        os.chdir(cwd)
    assert not res.failed
    old = {v.id for v in vs}
    ran = {seed: sum(P1 in res.results[v.id]["ran"] for v in more if v.seed == seed and v.id not in old)
           for seed in (2, 3)}
    # both r2 forms of a seed share one P1: seed 3's (new to this store) runs once, in a worker;
    # seed 2's ran already if the killed sweep's test did, else once here
    assert ran[3] == 1 and ran[2] <= 1, (ran, res.results)
    assert all(not res.results[v.id]["ran"] and not res.results[v.id]["linked"] for v in vs)


def test_summary_rows_and_intervals(tmp_path, monkeypatch):
    # evaluate's own headline.json keys (a summary key evaluate does not write would read None),
    # each with a value of its own, so a column read from the wrong key shows
    real = tables.headline(fake_episodes(60))
    assert set(summary.HEADLINE) <= set(real)
    vs = grid.variants({"sim.r2_form": ["literal", "product"]}, seeds=2)
    planned = [(v, tmp_path / v.id, None) for v in vs]
    for i, (_v, vdir, _) in enumerate(planned):
        t = vdir / "reports" / "tables"
        t.mkdir(parents=True)
        head = {k: 100.0 * j + i for j, k in enumerate(real)}
        (t / "headline.json").write_text(json.dumps(head))
        (t / "table4.csv").write_text("last_step,mean_distance_m,mean_disengagement,success_rate_pct\n"
                                      f"0,9,9,9\nP2,{1 + i},{0.5 + i / 10},{90 + i}\n")
    results = {v.id: {"error": None, "ran": ["evaluate"]} for v in vs}
    per_seed, agg = summary.rows(planned, results, ["sim.r2_form"], tmp_path / "out")
    keys = list(real)
    for i, r in enumerate(per_seed):
        for k in summary.HEADLINE:
            assert r[k] == 100.0 * keys.index(k) + i, k
    assert [r["p2_mean_distance_m"] for r in per_seed] == [1, 2, 3, 4]
    assert [r["p2_mean_disengagement"] for r in per_seed] == pytest.approx([0.5, 0.6, 0.7, 0.8])
    assert [r["p2_success_rate_pct"] for r in per_seed] == [90, 91, 92, 93]
    base = 100.0 * keys.index("p1_success_rate_pct")
    assert [(r["sim.r2_form"], r["seeds"], r["p1_success_rate_pct"]) for r in agg] == [
        ("literal", 2, base + 0.5), ("product", 2, base + 2.5)]
    closer = 100.0 * keys.index("p2_closer_m")
    assert agg[0]["p2_closer_m_lo"] < closer + 0.5 < agg[0]["p2_closer_m_hi"]
    # a rate's interval stays in 0-100: with 2 seeds the t interval ran to -585% and 685%
    for rate, (_v, vdir, _) in zip((100, 80), planned[:2], strict=True):
        (vdir / "reports" / "tables" / "table4.csv").write_text(
            f"last_step,mean_distance_m,mean_disengagement,success_rate_pct\nP2,1,0.5,{rate}\n")
    wide = summary.rows(planned, results, ["sim.r2_form"], tmp_path / "out")[1][0]
    assert (wide["p2_success_rate_pct"], wide["p2_success_rate_pct_lo"], wide["p2_success_rate_pct_hi"]) == (90, 0, 100)
    # an earlier run's report in the folder is not this run's result: a failed seed, and one
    # this run did not evaluate (--until, other base settings), keep their old numbers out
    stale = dict(results)
    stale[vs[0].id] = {"error": "RuntimeError: injected", "ran": []}
    stale[vs[1].id] = {"error": None, "ran": ["train-policy p2"], "up_to_date": ["synth"]}
    per_seed2, agg2 = summary.rows(planned, stale, ["sim.r2_form"], tmp_path / "out")
    assert [r["status"] for r in per_seed2[:2]] == ["failed", "not evaluated"]
    assert per_seed2[0]["report"] == per_seed2[1]["report"] == ""  # the CSV and JSON link no old report
    assert per_seed2[0]["p1_success_rate_pct"] is None and per_seed2[1]["p1_success_rate_pct"] is None
    assert (agg2[0]["seeds"], agg2[0]["status"], agg2[0]["p1_success_rate_pct"]) == (0, "1 failed, 1 not evaluated", None)
    assert agg2[0]["seed"] is None  # a count in its own column, not read as a seed
    assert agg2[1]["p1_success_rate_pct_n"] == 2 and agg[0]["p1_success_rate_pct_n"] == 2
    files = summary.write("s", planned, results, ["sim.r2_form"], tmp_path / "reports",
                          base={"config_file": "base.toml", "config_sha256": "ab" * 32, "quick": True, "until": None})
    md = (tmp_path / "reports" / "s" / "summary.md").read_text()
    assert "Base settings: `base.toml` (sha256 abababababab); **quick**" in md and "| status |" in md
    assert json.loads((tmp_path / "reports" / "s" / "summary.json").read_text())["base"]["quick"] is True
    assert {f.name for f in files} >= {"summary.csv", "summary.json", "summary.md", "tradeoff.png", "effects.png"}
    assert "[report](" in (tmp_path / "reports" / "s" / "summary.md").read_text()
    assert (tmp_path / "reports" / "s" / "effects.png").read_bytes()[:4] == b"\x89PNG"
    assert "(tradeoff.png)" in md and "(effects.png)" in md
    from approach_rl.sweep import figures

    def broken(*_args):
        raise RuntimeError("no figure today")

    monkeypatch.setattr(figures, "effects", broken)  # the summary shows only the figures drawn
    summary.write("s", planned, results, ["sim.r2_form"], tmp_path / "reports")
    md = (tmp_path / "reports" / "s" / "summary.md").read_text()
    assert "(tradeoff.png)" in md and "effects.png" not in md
    assert not (tmp_path / "reports" / "s" / "effects.png").exists()


def test_ray_missing_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ApproachRLError, match=r"pip install 'approach-rl\[ray\]'"):
        executors.Ray(run_variant, None, 1)


@pytest.mark.parametrize("name", ["../../outside", "/tmp/x", "a/b", "_store", ".hidden", ""])
def test_a_sweep_name_is_one_folder_name(tmp_path, name):
    vs = grid.variants({"sim.r2_form": ["literal"]}, seeds=1)
    with pytest.raises(ConfigError, match="sweep name: expected letters"):
        run_sweep(name, vs, executors.Inline(run_variant), root=tmp_path / "runs", quick=True, until="synth")
    assert not (tmp_path / "runs").exists() and not (tmp_path / "outside").exists()
    spec = tmp_path / "spec.toml"
    spec.write_text(f'[sweep]\nname = "{name}"\nuntil = "synth"\n[grid]\n"sim.r2_form" = ["literal"]\n')
    res = CliRunner().invoke(app, ["sweep", str(spec), "--storage", str(tmp_path / "runs"), "--quick"])
    assert res.exit_code != 0 and "sweep name: expected letters" in res.output, res.output
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("name", ["../../../outside/planted.txt", "/tmp/planted.txt"])
def test_a_store_entry_naming_a_file_outside_the_variant_is_refused(tmp_path, name):
    """A store on a shared file system is someone else's data: its entry's names must not make
    a sweep link a file over one outside the variant folder."""
    src = tmp_path / "v1"
    (src / "models").mkdir(parents=True)
    (src / "models" / "p1.pt").write_text("weights")
    store = Store(tmp_path / "store")
    store.root.mkdir()
    store.publish("k", src, [str(src / "models" / "p1.pt")], {"outputs": {}})
    entry = store.entry("k") / "entry.json"
    doc = json.loads(entry.read_text())
    doc["files"][name] = doc["files"]["models/p1.pt"]
    entry.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="expected file names inside the variant folder"):
        store.link_into("k", tmp_path / "v2" / "deep" / "er")
    assert not (tmp_path / "outside").exists() and not (tmp_path / "v2").exists()
    entry.write_text("{not json")
    with pytest.raises(InputError, match="expected a store entry written by approach-rl sweep"):
        store.link_into("k", tmp_path / "v2")


def test_prepare_checks_every_variant_first(tmp_path):
    vs = grid.variants({"sim.r2_form": ["literal", "nonsense"]}, seeds=1)
    with pytest.raises(ConfigError, match="r2_form"):
        prepare("bad", vs, tmp_path, None, quick=True)


def test_ray_executor_on_a_local_instance(root, first):
    """Ray (a dev dependency) on a local instance limited to this machine's CPUs: the same
    variants give the same files as in-process."""
    ray = pytest.importorskip("ray")
    vs, _ = first
    cwd = os.getcwd()
    os.chdir(root)
    try:
        res = run_sweep("on-ray", vs, executors.Ray(run_variant, None, 1), root=Path("runs"),
                        config_file=Path("tiny.toml"), until=P1, swept=["sim.r2_form"])
    finally:
        os.chdir(cwd)
        ray.shutdown()
    assert not res.failed and all(not r["ran"] for r in res.results.values())  # all from the store

    def outputs(sweep, v):
        lock = json.loads((root / "runs" / sweep / v.id / "data/processed/approach-rl.lock.json").read_text())
        return {name: sorted(e["outputs"].values()) for name, e in lock.items()}

    assert all(outputs("on-ray", v) == outputs("first", v) for v in vs)


def test_a_link_planted_at_a_variants_log_fails_that_variant_only(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("mine\n")
    vdir = tmp_path / "v"
    vdir.mkdir()
    os.symlink(victim, vdir / "sweep.log")
    out = run_variant(str(vdir), str(tmp_path / "raw"), str(tmp_path / "store"), "synth", None)
    assert "expected a file approach-rl writes, got a symbolic link" in out["error"]
    assert victim.read_text() == "mine\n"


def test_a_sweep_may_not_name_a_remote_cluster(tmp_path):
    # every variant failed after the shared stages ran, reading back its own approach-rl.toml
    with pytest.raises(ConfigError, match=r'sweep variant .*: \[ar\] grid_address: expected "" or "auto" in a config file, '
                       r'got "10.0.0.1:6379"'):
        prepare("s", [grid.Variant({"ar.grid_address": "10.0.0.1:6379"}, 0)], tmp_path, None, True)
    assert not (tmp_path / "s").exists()
    assert resolve(grid.Variant({"ar.grid_address": "auto"}, 0), None, True).ar.grid_address == "auto"


def test_sweeping_synth_over_a_users_own_recordings_says_it_does_nothing(tmp_path, monkeypatch):
    from approach_rl.sweep import run as sweep_run

    raw = tmp_path / "raw"
    raw.mkdir()
    (raw / "manifest.csv").write_text("recording,modality,participant,activity,start_s,end_s,fps\n")
    said = []
    monkeypatch.setattr(sweep_run, "warn", said.append)
    monkeypatch.setattr(sweep_run, "_drive", lambda executor, todo: {})
    monkeypatch.setattr(sweep_run, "_shared_inputs", lambda cfg, paths: {})
    run_sweep("own", grid.variants({"synth.seed": [0, 1]}, 1), executors.make("inline", run_variant, tasks=2),
              root=tmp_path / "runs", quick=True, raw_dir=raw, swept=["synth.seed"])
    assert len(said) == 1 and "synth.seed swept, but" in said[0] and "every variant reads the same data" in said[0]


def test_one_value_written_two_ways_is_one_variant(tmp_path):
    vs = grid.variants(grid.parse_sets(["sim.p2_failure_reward=-1,-1.0"]), 1)
    with pytest.raises(ConfigError, match="resolve to the same settings"):
        prepare("dup", vs, tmp_path, None, True)
    assert not (tmp_path / "dup").exists()


def test_a_dead_local_worker_fails_its_tasks_not_the_sweep():
    # it used to end the sweep with a BrokenProcessPool traceback, no summary written
    from _dying_task import task

    ex = executors.make("local", task, workers=2, tasks=5)
    results = dict(executors.run_all(ex, [(i,) for i in range(5)]))
    assert sorted(results) == [0, 1, 2, 3, 4]
    assert "worker died" in results[1]["error"]
    # the tasks the broken pool held fail with it: task 1's neighbour, and under load also the
    # task submitted before the pool noticed the death; everything later runs in a fresh pool
    failed = [i for i in (0, 2, 3) if results[i]["error"] is not None]
    assert len(failed) <= 1 and results[4]["error"] is None, results


def test_workers_of_a_killed_sweep_finish_their_task_then_exit(tmp_path):
    # after a SIGKILL of the sweep, its idle workers stayed alive (about 350 MB each) for good
    code = f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import _dying_task; _dying_task.parent({str(tmp_path)!r})"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    pids = [int(p) for p in proc.stdout.readline().split()]
    assert len(pids) == 2
    proc.send_signal(signal.SIGKILL)
    proc.wait()

    def alive(pid: int) -> bool:  # a zombie (exited, not yet reaped by init) counts as gone
        try:
            state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return False
        return state not in ("Z", "X")

    deadline = time.time() + 20
    while time.time() < deadline and any(alive(p) for p in pids):
        time.sleep(0.2)
    assert not any(alive(p) for p in pids)
    assert (tmp_path / "done0").exists()  # the running task was finished first


def test_an_interrupted_run_all_ends_its_running_tasks(tmp_path):
    # a Ctrl-C'd sweep waited at exit for a worker to run its variant to the end
    import functools

    from _dying_task import slow_task

    ex = executors.make("local", functools.partial(slow_task, str(tmp_path)), workers=1, tasks=1)

    def interrupted_wait(handles):  # Ctrl-C while the sweep waits on a running task
        deadline = time.time() + 30
        while not (tmp_path / "pid0").exists() and time.time() < deadline:
            time.sleep(0.05)
        raise KeyboardInterrupt

    ex.wait = interrupted_wait
    with pytest.raises(KeyboardInterrupt):
        next(executors.run_all(ex, [(0,)]))
    pid = int((tmp_path / "pid0").read_text())
    time.sleep(3.0)  # past the task's own 2 s: had it kept running it would have marked itself done
    assert not (tmp_path / "done0").exists()
    assert not Path(f"/proc/{pid}").exists() or \
        Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] in ("Z", "X")


class _FakeRay:
    """Just what executors.Ray calls, so its checks run without starting Ray."""

    def __init__(self, cpus: float, fail: Exception | None = None) -> None:
        self.cpus, self.fail, self.inits = cpus, fail, []

    def is_initialized(self) -> bool:
        return False

    def init(self, **kw) -> None:
        self.inits.append(kw)
        if self.fail is not None:
            raise self.fail

    def cluster_resources(self) -> dict:
        return {"CPU": self.cpus}

    def remote(self, **kw):
        return lambda fn: fn


def test_ray_refuses_a_task_larger_than_the_local_instance(monkeypatch):
    # --cpus-per-variant 4 on 2 cores: the task was never scheduled and the sweep waited silently
    fake = _FakeRay(2)
    monkeypatch.setitem(sys.modules, "ray", fake)
    with pytest.raises(ConfigError, match=r"--cpus-per-variant 4: each task asks for 4 CPU\(s\) and the Ray "
                       r"instance on this machine has 2; ask for at most 2"):
        executors.Ray(run_variant, None, 4)
    with pytest.raises(ConfigError, match=r"--device cuda: each task asks for 1 GPU\(s\) .* has 0"):
        executors.Ray(run_variant, None, 1, gpus=1.0)
    # a new local instance even where `ray start` left one running (joining it refused num_cpus)
    assert fake.inits[0]["address"] == "local" and "num_cpus" in fake.inits[0]
    assert executors.Ray(run_variant, None, 2).slots == 1


def test_ray_on_a_cluster_warns_of_a_task_it_cannot_place_yet(monkeypatch):
    said: list[str] = []
    monkeypatch.setitem(sys.modules, "ray", _FakeRay(2))
    monkeypatch.setattr(executors, "warn", said.append)
    executors.Ray(run_variant, "10.0.0.1:6379", 4)  # an autoscaler may add nodes: not refused
    assert len(said) == 1 and "its tasks wait until the cluster grows" in said[0]


def test_ray_address_with_no_cluster_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", _FakeRay(2, ConnectionError("Could not find any running Ray instance.\nmore")))
    with pytest.raises(ApproachRLError, match=r"^--address auto: no Ray cluster answered \(Could not find any "
                       r"running Ray instance.\); start one with `ray start --head`"):
        executors.Ray(run_variant, "auto", 1)


def test_ray_address_where_nothing_listens_is_one_line_at_once(monkeypatch):
    # Ray retried a head that did not answer for minutes, a warning every 30 s
    import socket

    fake = _FakeRay(2)
    monkeypatch.setitem(sys.modules, "ray", fake)
    with socket.socket() as s:  # a port that was free a moment ago: nothing listens on it
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ApproachRLError, match=rf"^--address 127.0.0.1:{port}: nothing answered there within 5 s"):
        executors.Ray(run_variant, f"127.0.0.1:{port}", 1)
    assert fake.inits == []  # refused before Ray was asked
    with socket.socket() as server:  # a head that listens passes the check
        server.bind(("127.0.0.1", 0))
        server.listen()
        executors.Ray(run_variant, f"127.0.0.1:{server.getsockname()[1]}", 1)
    assert fake.inits[0]["address"].startswith("127.0.0.1:")


def test_the_summary_names_the_projects_own_config_as_the_base(tmp_path, monkeypatch):
    # with no -c the variants read ./approach-rl.toml, and the summary said "the defaults"
    monkeypatch.chdir(tmp_path)
    Path("approach-rl.toml").write_text('[sim]\nr1_step_cost = 0.25\n')
    vs = grid.variants({"sim.r2_form": ["literal"]}, seeds=1)
    res = run_sweep("own", vs, executors.Inline(run_variant), quick=True, until="synth")
    base = json.loads((res.summary_files[0].parent / "summary.json").read_text())["base"]
    assert base["config_file"] == "approach-rl.toml"
    assert base["config_sha256"] == hashlib.sha256(Path("approach-rl.toml").read_bytes()).hexdigest()
    assert "Base settings: `approach-rl.toml`" in (res.summary_files[0].parent / "summary.md").read_text()
