"""A sweep spec or --set from someone else: data only, one-line errors, no way out of runs/."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _fake_episodes import fake_episodes
from approach_rl.cli.main import app
from approach_rl.errors import ConfigError
from approach_rl.evaluate import tables
from approach_rl.sweep import grid, summary
from approach_rl.sweep.run import prepare
from typer.testing import CliRunner

cli = CliRunner()
ACTIONS = {"sim.actions.L": [[0.0, 30.0]], "sim.actions.R": [[0.0, -30.0]]}


def test_a_key_naming_a_path_stays_one_folder_under_the_sweep(tmp_path, in_tmp):
    # [sim] actions names are free-form: "/tmp/x/ESCAPED" made a variant folder at /tmp/x
    outside = tmp_path / "outside"
    axes = {f"sim.actions.{outside}/ESCAPED": [[0.4, 0.0]], **ACTIONS}
    (v,) = grid.variants(axes, 1)
    assert "/" not in v.id
    (vdir, _, _), = [(d, v, c) for v, d, c in prepare("s", [v], in_tmp / "runs", None, True)]
    assert vdir.parent == (in_tmp / "runs" / "s").resolve() and not outside.exists()


@pytest.mark.parametrize(("text", "message"), [
    ("sweep = 3\n[grid]\n\"sim.r2_form\" = [\"literal\"]\n", r"sweep = 3: expected a \[sweep\] table"),
    ("grid = 3\n", r"grid = 3: expected a \[grid\] table"),
    ("[grid]\n\"sim.r2_form\" = [1979-05-27]\n", r"\[grid\] 'sim.r2_form': expected a string, number, boolean .* got date"),
    ("[grid]\n\".x\" = [1]\n", r"\[grid\] '.x': expected \"TABLE.KEY\""),
    ("[[cases]]\n\"sim.r2_form\" = 1979-05-27\n", r"\[\[cases\]\] 1 'sim.r2_form': expected a string"),
])
def test_a_spec_of_the_wrong_shape_is_one_line(tmp_path, text, message):
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    with pytest.raises(ConfigError, match=message):
        grid.read_spec(spec)


def test_a_spec_that_is_not_utf8_or_is_a_folder_is_one_line(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_bytes(b"\xff\xfe[grid]\n")
    with pytest.raises(ConfigError, match=r"s.toml: expected UTF-8 TOML text, got byte 0xff at offset 0"):
        grid.read_spec(spec)
    with pytest.raises(ConfigError, match="got a folder"):
        grid.read_spec(tmp_path)


def test_set_values_and_keys_are_checked():
    with pytest.raises(ConfigError, match=r"--set value '1979-05-27': expected a string, number"):
        grid.parse_sets(["sim.r2_form=1979-05-27"])
    with pytest.raises(ConfigError, match=r"--set 'sim..x=1': expected TABLE.KEY"):
        grid.parse_sets(["sim..x=1"])
    with pytest.raises(ConfigError, match=r"'sim.r2_form.x' and 'sim.r2_form' both swept"):
        grid.variants({"sim.r2_form": ["literal"], "sim.r2_form.x": [1]}, 1)
    with pytest.raises(ConfigError, match=r"'sim.r2_form' is swept and so are keys inside it"):
        grid.variants({"sim.r2_form.x": [1], "sim.r2_form": ["literal"]}, 1)
    with pytest.raises(ConfigError, match=r"two variants would be the same run \(sim.r2_form=\"literal\", seed 0\)"):
        grid.variants({"sim.r2_form": ["literal", "literal"]}, 1)


def test_a_specs_config_is_read_beside_it_and_only_there(tmp_path_factory, in_tmp):
    sub = in_tmp / "sub"
    sub.mkdir()
    (sub / "base.toml").write_text("[sim]\nr2_form = \"literal\"\n")
    assert grid.spec_config(sub / "spec.toml", "base.toml") == sub / "base.toml"
    elsewhere = tmp_path_factory.mktemp("other") / "elsewhere.toml"
    elsewhere.write_text("")
    with pytest.raises(ConfigError, match=r"config = .*elsewhere.toml.*: expected a file inside the spec's folder"):
        grid.spec_config(sub / "spec.toml", str(elsewhere))


def test_cli_refuses_set_over_a_cases_key_and_bad_values_at_once(in_tmp):
    spec = in_tmp / "s.toml"
    spec.write_text("[[cases]]\n\"sim.r2_form\" = \"product\"\n\"sim.p2_failure_reward\" = 0.0\n"
                    "[[cases]]\n\"sim.r2_form\" = \"literal\"\n\"sim.p2_failure_reward\" = -10.0\n")
    r = cli.invoke(app, ["sweep", str(spec), "--set", "sim.r2_form=product"])
    assert r.exit_code == 2 and "--set sim.r2_form: the spec's [[cases]] set it" in r.output, r.output
    r = cli.invoke(app, ["sweep", "--set", "sim.p2_failure_reward=-1,abc", "--quick"])
    assert r.exit_code == 2 and "sweep variant p2_failure_reward-abc" in r.output and "command line" not in r.output
    # the demo's folds: refused before synth runs in any variant, as `run` refuses them
    r = cli.invoke(app, ["sweep", "--set", "synth.participants=2,3", "--until", "train-ar"])
    assert r.exit_code == 2 and "[synth] participants = 2: expected at least [ar] folds = 5" in r.output, r.output
    assert not (in_tmp / "runs").exists()
    for bad in (["--cpus-per-variant", "0"], ["--workers", "-1"], ["--device", "gpu"]):
        assert cli.invoke(app, ["sweep", "--set", "sim.r2_form=literal", *bad]).exit_code == 2, bad


def test_summary_of_list_valued_axes_rates_and_failed_rows(tmp_path):
    real = tables.headline(fake_episodes(60))
    vs = grid.variants({"sim.start_gap_m": [[0.5, 1.0], [0.2, 0.4]]}, seeds=1)
    planned = [(v, tmp_path / v.id, None) for v in vs]
    for i, (_v, vdir, _) in enumerate(planned):
        t = vdir / "reports" / "tables"
        t.mkdir(parents=True)
        (t / "headline.json").write_text(json.dumps({**real, "p1p2_success_rate_pct": 99.95 + i / 100}))
        (t / "table4.csv").write_text("last_step,mean_distance_m,mean_disengagement,success_rate_pct\nP2,1,0.5,90\n")
    out = tmp_path / "reports"
    (out / "s").mkdir(parents=True)
    (out / "s" / "effects.png").write_text("STALE")
    results = {vs[0].id: {"error": None, "ran": ["evaluate"]}, vs[1].id: {"error": "RuntimeError: x", "ran": []}}
    files = summary.write("s", planned, results, ["sim.start_gap_m"], out)
    assert out / "s" / "effects.png" in files and (out / "s" / "effects.png").read_bytes()[:4] == b"\x89PNG"
    md = (out / "s" / "summary.md").read_text()
    assert "99.95" in md and "| 100.0 |" not in md
    assert md.count("[report](") == 1  # the failed variant links no report (it may be an old one)


def test_a_variant_whose_activities_the_simulation_cannot_model_is_refused_up_front(in_tmp):
    # run refused it before ingest; a sweep ran synth, ingest and train-ar in every variant first
    seven = '["PC","Phone","TV","Coffee","Iron","Couch","Walk"]'
    r = cli.invoke(app, ["sweep", "--set", f"ingest.activities={seven}", "--set", "sim.r2_form=literal"])
    assert r.exit_code == 2 and "[ingest] activities = " in r.output, r.output
    assert not (in_tmp / "runs").exists()


def test_an_unquoted_dotted_grid_key_says_to_quote_it(in_tmp):
    # TOML reads sim.r2_form = [...] as a table sim: the message asked for TABLE.KEY, which it was
    (in_tmp / "s.toml").write_text('[sweep]\nquick = true\n[grid]\nsim.r2_form = ["literal", "product"]\n')
    r = cli.invoke(app, ["sweep", "s.toml"])
    assert r.exit_code == 2 and 'put the key in quotes, "sim.r2_form" = [...]' in " ".join(r.output.split()), r.output


def test_a_policy_seed_swept_with_sweep_seeds_is_warned_of(in_tmp, monkeypatch):
    # grid point seed 0 at sweep seed 1 and seed 1 at sweep seed 0 trained one policy seed
    from approach_rl.sweep import run as sweep_run

    said: list[str] = []
    monkeypatch.setattr(sweep_run, "warn", said.append)
    monkeypatch.setattr(sweep_run, "_drive", lambda executor, todo: {})  # nothing trained here
    variants = grid.variants({"policy.p1.seed": [0, 1]}, seeds=2)
    sweep_run.run_sweep("s", variants, executor=None, quick=True, swept=["policy.p1.seed"])
    assert [m for m in said if "policy.p1.seed swept with several sweep seeds" in m], said
    said.clear()
    sweep_run.run_sweep("t", grid.variants({"policy.p1.seed": [0, 1]}, seeds=1), executor=None, quick=True,
                        swept=["policy.p1.seed"])
    assert not [m for m in said if "sweep seeds" in m]


def test_a_bad_until_or_executor_names_where_it_was_set(in_tmp):
    # a spec's value was blamed on --until / --executor, flags the user never gave
    grid_toml = '[grid]\n"sim.r2_form" = ["literal", "product"]\n'
    (in_tmp / "u.toml").write_text('[sweep]\nquick = true\nuntil = "p2"\n' + grid_toml)
    (in_tmp / "e.toml").write_text('[sweep]\nquick = true\nexecutor = "locl"\n' + grid_toml)
    for args, start in ((["u.toml"], "u.toml: [sweep] until: expected one of"),
                        (["u.toml", "--until", "p3"], "--until: expected one of"),
                        (["e.toml"], "e.toml: [sweep] executor: expected local, ray, inline")):
        r = cli.invoke(app, ["sweep", *args])
        assert r.exit_code == 2 and f"error: {start}" in " ".join(r.output.split()), (args, r.output)


def test_a_variants_bad_value_is_not_blamed_on_an_option_holding_the_same_value(in_tmp):
    # --cpus-per-variant defaults to 1: "--cpus-per-variant 1: [ar] folds = 1" was printed
    r = cli.invoke(app, ["sweep", "--quick", "--set", "ar.folds=1,3"])
    out = " ".join(r.output.split())
    assert r.exit_code == 2 and "sweep variant folds-1" in out and "--cpus-per-variant" not in out, r.output


def test_an_unnamed_sweep_is_named_by_its_spec_file_or_its_keys(tmp_path):
    # both used to be "sweep": a second unnamed sweep wrote its summary over the first's
    assert grid.default_name(Path("studies/my study.toml"), []) == "my-study"
    assert grid.default_name(None, ["sim.r2_form", "sim.p2_failure_reward"]) == "r2_form-p2_failure_reward"
    assert grid.default_name(Path("_store.toml"), []) == "store"  # not the store's folder
    assert grid.default_name(Path("...toml"), []) == "sweep"
    res = cli.invoke(app, ["sweep", "--set", "sim.r2_form=literal", "--quick", "--until", "synth",
                           "--executor", "inline", "--storage", str(tmp_path / "runs")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "reports" / "sweep" / "r2_form" / "summary.json").is_file()
    assert (tmp_path / "runs" / "r2_form").is_dir()


def test_a_flag_of_the_other_executor_is_warned_of_not_dropped_silently(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # a bad value stops the sweep at its up-front check, after the flags were read
    r = cli.invoke(app, ["sweep", "--set", "sim.r2_form=nope", "--executor", "local",
                         "--address", "10.0.0.1:6379", "--cpus-per-variant", "2"])
    assert r.exit_code != 0 and "--address, --cpus-per-variant: Ray-only, ignored with --executor local" in r.stderr
    r = cli.invoke(app, ["sweep", "--set", "sim.r2_form=nope", "--executor", "ray", "--workers", "3"])
    assert "--workers: local-only, ignored with --executor ray" in r.stderr
