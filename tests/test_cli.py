from __future__ import annotations

import subprocess
import sys

from approach_rl import __version__
from approach_rl.cli.main import app
from typer.testing import CliRunner

runner = CliRunner()


def test_settings_and_stage_specs_do_not_import_torch(tmp_path):
    """`--help`, `status` and a sweep's parent only read settings and stage specs: torch's
    2-3 s import, and pandas' 0.25 s, stay out of them (approach_rl.lazy, stages.deferred)."""
    code = ("import sys\n"
            "from approach_rl.cli.main import app\n"
            "from approach_rl import runner, settings\n"
            "from approach_rl.paths import Paths\n"
            "cfg = settings.load(quick=True)\n"
            "from approach_rl.errors import ApproachRLError\n"
            "for stage in runner.STAGES:\n"
            "    try:\n"
            "        stage.spec(cfg, Paths())\n"
            "    except ApproachRLError:  # an empty folder: ingest's spec asks for a manifest\n"
            "        pass\n"
            "    assert 'torch' not in sys.modules and 'pandas' not in sys.modules, stage.name\n"
            "from approach_rl import ar, policy\n"
            "assert ar.load_recognizer and policy.PolicyNet and 'torch' in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, check=True)


def test_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert __version__ in result.output


COMMANDS = ["run", "synth", "ingest", "train-ar", "derive-ranges", "train-policy", "evaluate",
            "export", "status", "sweep", "config"]


def test_help_lists_commands():
    assert [c.name for c in app.registered_commands] == COMMANDS
    result = runner.invoke(app, ["--help"], terminal_width=200)
    assert result.exit_code == 0
    for name in COMMANDS:
        summary = next(c.callback.__doc__ for c in app.registered_commands if c.name == name)
        # each command's row shows its name and the start of its docstring
        assert any(f" {name} " in line and summary.split()[0] in line
                   for line in result.output.splitlines()), name


def test_error_keeps_table_name_and_exits_nonzero(in_tmp):
    (in_tmp / "approach-rl.toml").write_text("[sim]\nfov_deg = -1\n")
    result = runner.invoke(app, ["derive-ranges"])
    assert result.exit_code != 0
    assert "[sim] fov_deg = -1.0: expected a number in (0, 360]" in result.output
    assert "Traceback" not in result.output


def test_an_error_on_line_100_prints_the_line_number(in_tmp):
    """rich reads ":100:" as an emoji code; the error must keep "manifest.csv:100:"."""
    raw = in_tmp / "data" / "raw"
    raw.mkdir(parents=True)
    (raw / "e4").mkdir()
    (raw / "e4" / "ACC.csv").write_text("1.0, 1.0, 1.0\n32.0, 32.0, 32.0\n" + "1,2,64\n" * 3200)
    rows = "".join(f"e4,wearable,P1,PC,{i},{i + 0.5},\n" for i in range(98))
    (raw / "manifest.csv").write_text("recording,modality,participant,activity,start_s,end_s,fps\n" + rows
                                      + "x,wearable,P1,Yoga,0,1,\n")
    result = runner.invoke(app, ["ingest"])
    assert result.exit_code != 0 and "manifest.csv:100: expected" in result.output, result.output


def test_train_policy_names_every_policy_it_knows():
    result = runner.invoke(app, ["train-policy", "p3"])
    assert result.exit_code == 2 and "expected p1, p2 or p2-other, got 'p3'" in result.output
    assert "<which>" not in runner.invoke(app, ["train-policy", "--help"]).output


def test_on_off_flags_show_no_value_type_in_help():
    """typer prints ``<bool>`` beside a flag unless told otherwise, which reads as if the flag
    took a value: not beside ours nor typer's own --help and completion ones (cli/main.py)."""
    for args in ([], *([name] for name in COMMANDS)):
        result = runner.invoke(app, [*args, "--help"], terminal_width=200)
        assert result.exit_code == 0 and "--help" in result.output, args
        shown = [line for line in result.output.splitlines()
                 if "<bool>" in line or ("<int>" in line and "--verbose" in line)]
        assert shown == [], (args, shown)


def test_usage_errors_are_one_line_naming_the_command():
    """An unknown option, a missing argument and a badly typed value: one line each, exit 2,
    naming the command whose --help explains it (typer's own form is a usage line, a hint and
    a boxed panel)."""
    cases = {
        ("train-ar", "--bogus"): "No such option: --bogus",
        ("train-policy",): "Missing argument 'which'",
        ("train-policy", "p1", "--episodes", "abc"): "Invalid value for '--episodes'",
        # raised without a context: the command is found among the arguments
        ("ingest", "--raw-dir"): "Option '--raw-dir' requires an argument (see",
    }
    for args, expected in cases.items():
        r = runner.invoke(app, list(args), terminal_width=80)
        lines = r.output.strip().splitlines()
        assert r.exit_code == 2 and len(lines) == 1, r.output
        assert lines[0].startswith("error: ") and expected in lines[0], r.output
        assert f"`approach-rl {args[0]} --help`" in lines[0], r.output


def test_no_arguments_still_print_the_help():
    r = runner.invoke(app, [])
    assert r.exit_code == 2 and "train-policy" in r.output and "error:" not in r.output


def test_a_global_option_after_the_command_says_where_it_goes():
    r = runner.invoke(app, ["run", "-v", "--quick"], terminal_width=80)
    assert r.exit_code == 2 and len(r.output.strip().splitlines()) == 1, r.output
    assert "-v is an option of approach-rl itself: put it before the command, `approach-rl -v run ...`" in r.output

