"""Text inputs that are not UTF-8 (Excel's Windows-1252, UTF-16) are one line naming the file
and the line; a UTF-8 byte-order mark is accepted everywhere."""

from __future__ import annotations

import pytest
from approach_rl.cli.main import app
from approach_rl.errors import InputError
from approach_rl.ingest import accel_csv, e4
from approach_rl.sim import derive
from typer.testing import CliRunner

runner = CliRunner()
E4_HEAD = "1.0, 1.0, 1.0\n32.0, 32.0, 32.0\n"


def test_an_acc_csv_with_a_latin1_byte_names_its_line(tmp_path):
    p = tmp_path / "ACC.csv"
    p.write_bytes((E4_HEAD + "1,2,64\n" * 5).encode() + b"1,2,64 \xb0\n")
    with pytest.raises(InputError, match=r"ACC.csv:8: expected UTF-8 text, got the byte 0xb0"):
        e4.read_acc(p)


def test_a_utf16_accelerometer_csv_is_one_line(tmp_path):
    p = tmp_path / "a.csv"
    p.write_bytes("x,y,z\n0,0,1\n".encode("utf-16"))
    with pytest.raises(InputError, match=r"a.csv:1: expected UTF-8 text.*CSV UTF-8"):
        accel_csv.read_csv(p, "", 32.0, "g")


def test_a_cp1252_manifest_and_toml_through_the_cli(in_tmp):
    raw = in_tmp / "data" / "raw"
    raw.mkdir(parents=True)
    (raw / "manifest.csv").write_bytes(
        "recording,modality,participant,activity,start_s,end_s,fps\ne4,wearable,Müller,PC,0,1,\n".encode("cp1252"))
    res = runner.invoke(app, ["ingest"])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1, res.output
    assert "manifest.csv:2: expected UTF-8 text, got the byte 0xfc" in res.output
    (in_tmp / "approach-rl.toml").write_bytes("[sim]\n# café\nr1_success = 1.0\n".encode("cp1252"))
    res = runner.invoke(app, ["status"])
    assert res.exit_code == 2 and "approach-rl.toml:2: expected UTF-8 text, got the byte 0xe9" in res.output
    assert "Traceback" not in res.output


def test_a_byte_order_mark_is_accepted(in_tmp):
    (in_tmp / "approach-rl.toml").write_bytes(b"\xef\xbb\xbf[sim]\nr1_success = 1.0\n")
    assert runner.invoke(app, ["status"]).exit_code == 0
    p = in_tmp / "disengagement.csv"
    rows = "".join(f"p1,{a},{d},{s}\n" for a in ("PC", "Phone", "TV", "Coffee", "Iron", "Couch")
                   for d, s in ((1.5, 20), (2.5, 60)))
    p.write_bytes(b"\xef\xbb\xbf" + ("participant,activity,distance_m,disengagement\n" + rows).encode())
    assert derive.read_ranges(p, derive.SimConfig())["PC"]["far"] == pytest.approx((0.6, 0.6))
