from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from approach_rl import ACTIVITIES, ingest
from approach_rl import runner as pipeline
from approach_rl.errors import InputError
from approach_rl.ingest import accel_csv, e4, manifest
from approach_rl.paths import Paths
from approach_rl.settings import Settings

G = accel_csv.STANDARD_GRAVITY
E4_HEAD = "1600000000.000000, 1600000000.000000, 1600000000.000000\n{r:.6f}, {r:.6f}, {r:.6f}\n"
MAN = "recording,modality,participant,activity,start_s,end_s,fps"


def _counts(n: int, rate: float) -> np.ndarray:
    """E4-like integer counts (1/64 g), so the CSV and the E4 file hold exactly the same samples."""
    t = np.arange(n) / rate
    return np.stack([np.round(30 * np.sin(t)), np.round(10 * np.cos(3 * t)), np.full_like(t, 64)], 1).astype(int)


def _write_e4(path: Path, counts: np.ndarray, rate: float = 32.0) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(E4_HEAD.format(r=rate) + "".join(f"{a},{b},{c}\n" for a, b, c in counts))
    return path


def _write_csv(path: Path, header: str, rows) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + "\n" + "".join(r + "\n" for r in rows))
    return path


def _run(raw: Path):
    paths = Paths(raw=raw, processed=raw.parent / "processed")
    return pipeline.run_stage(ingest.STAGE, Settings(), paths=paths).result


@pytest.mark.parametrize("rate", [32.0, 50.0, 100.0])
def test_formats_match_e4(tmp_path, rate):
    """Seconds + g, ms + m/s^2, ns, and a fixed rate without time column all give the E4 samples."""
    c = _counts(int(rate * 20), rate)
    ref = e4.read_acc(_write_e4(tmp_path / "ACC.csv", c, rate)).xyz_g
    g = c / 64
    t0 = 1_600_000_000
    files = {
        ("s", None, "g"): ("Time,X,Y,Z", [f"{t0 + i / rate:.6f},{a},{b},{z}" for i, (a, b, z) in enumerate(g)]),
        ("ms", None, "m/s^2"): ("timestamp;ax;ay;az",
                                [f"{t0 * 1000 + i * 1000 / rate:.3f};{a * G:.17g};{b * G:.17g};{z * G:.17g}"
                                 for i, (a, b, z) in enumerate(g)]),
        ("ns", None, "g"): ("t,acc_x,acc_y,acc_z,label",
                            [f"{t0 * 10**9 + round(i * 1e9 / rate)},{a},{b},{z},walk" for i, (a, b, z) in enumerate(g)]),
        ("", rate, "g"): ("x,y,z", [f"{a},{b},{z}" for a, b, z in g]),
        ("us", None, "g"): ("t,x,y,z", [f"{t0 * 10**6 + round(i * 1e6 / rate)},{a},{b},{z}" for i, (a, b, z) in enumerate(g)]),
    }
    for (unit, r, acc_unit), (head, rows) in files.items():
        acc = accel_csv.read_csv(_write_csv(tmp_path / "a.csv", head, rows), unit, r, acc_unit)
        assert acc.xyz_g.shape == ref.shape and acc.xyz_g.dtype == np.float32, (unit, r)
        np.testing.assert_allclose(acc.xyz_g, ref, atol=1e-5, err_msg=str((unit, r)))
        assert acc.rate_hz == pytest.approx(rate, rel=1e-6)


@pytest.mark.parametrize("unit, rate", [("s", None), ("", 64.0)])
def test_downsampling_averages_away_motion_faster_than_32_hz(tmp_path, unit, rate):
    """As for the E4 (test_ingest_e4): a 32 Hz vibration sampled at 64 Hz averages to 0."""
    x = np.where(np.arange(1280) % 2 == 0, 0.625, -0.625)
    rows = [f"{i / 64:.6f},{v},0,1" if unit else f"{v},0,1" for i, v in enumerate(x)]
    acc = accel_csv.read_csv(_write_csv(tmp_path / "a.csv", "time,x,y,z" if unit else "x,y,z", rows),
                             unit, rate, "g")
    np.testing.assert_allclose(acc.xyz_g[1:-1, 0], 0.0, atol=1e-6)


def test_irregular_times_resampled(tmp_path):
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.015, 0.025, 2000))  # a phone's jittery ~50 Hz
    rows = [f"{s:.6f},{np.sin(s)},0,{G}" for s in t]
    acc = accel_csv.read_csv(_write_csv(tmp_path / "a.csv", "time,x,y,z", rows), "s", None, "m/s^2")
    grid = np.arange(acc.xyz_g.shape[0]) / 32 + t[0]
    assert acc.xyz_g.shape[0] == int((t[-1] - t[0]) * 32) + 1
    np.testing.assert_allclose(acc.xyz_g[:, 0] * G, np.sin(grid), atol=0.02)
    np.testing.assert_allclose(acc.xyz_g[:, 2], 1.0, atol=1e-6)


def test_stage_windows_equal_e4_and_old_manifest(tmp_path):
    c = _counts(3000, 32.0)
    raw = tmp_path / "data" / "raw"
    _write_e4(raw / "e4" / "ACC.csv", c)
    _write_csv(raw / "watch" / "P1.csv", "timestamp,x,y,z", [f"{i * 1000 / 32:.4f},{a},{b},{z}"
                                                              for i, (a, b, z) in enumerate(c * G / 64)])
    # the old header, no format column: every wearable row is read as E4
    (raw / "manifest.csv").write_text(f"{MAN}\ne4,wearable,P1,PC,0,40,\ne4,wearable,P1,phone,45,93.75,\n")
    with h5py.File(_run(raw).wearable) as f:
        X_e4, start_e4 = f["X"][:], f["start_s"][:]
    (raw / "manifest.csv").write_text(
        f"{MAN},format,accel_unit,time_unit\nwatch/P1.csv,wearable,P1,PC,0,40,,CSV,m/s2,ms\n"
        "watch/P1.csv,wearable,P1,phone,45,93.75,,csv,m/s^2,ms\n")
    with h5py.File(_run(raw).wearable) as f:
        assert len(X_e4) == 5 and f["X"].shape == X_e4.shape
        np.testing.assert_allclose(f["X"][:], X_e4, atol=1e-5)
        np.testing.assert_array_equal(f["start_s"][:], start_e4)
        assert list(f["recording"].asstr()[:]) == ["watch/P1.csv"] * 5


@pytest.mark.parametrize(
    "head, rows, opts, match",
    [
        ("time,x,y", ["0,1,2"], ("s", None, "g"), r"a.csv:1: expected a z column named z or az or acc_z"),
        ("x,y,z", ["0,1,2"], ("s", None, "g"), r"a.csv:1: expected a time column .*or set rate_hz"),
        ("time,x,x,y,z", ["0,1,1,2,3"], ("s", None, "g"), r"a.csv:1: expected one x column, got 2"),
        ("time,x,y,z", ["0,1,2,3", "0.1,1,oops,3"], ("s", None, "g"), r"a.csv:3: expected numbers .*'0.1,1,oops,3'"),
        ("time,x,y,z", ["0,1,2,3", "", "0.1,1,2"], ("s", None, "g"), r"a.csv:4: expected 4 fields .*got 3"),
        ("time,x,y,z", ["0,1,2,3", "0.1,1,2,3", "0.1,1,2,3"], ("s", None, "g"), r"a.csv:4: expected increasing time"),
        ("time,x,y,z", [f"{i / 10},1,2,3" for i in range(100)] + ["", "15,1,2,3"], ("s", None, "g"),
         r"a.csv:103: expected samples at most 1 s apart"),
        ("time,x,y,z", [], ("s", None, "g"), r"a.csv:2: expected accelerometer rows after the header, got none"),
        ("", [], ("s", None, "g"), r"a.csv:1: expected a header row"),
        ("x,y,z", ["1,2,nan"], ("", 32.0, "g"), r"a.csv:2: expected finite numbers"),
        # a field the header does not name: pandas would take it for the row index, shifting the axes
        ("x,y,z", ["0.1,0.2,0.97,87"] * 5, ("", 32.0, "g"), r"a.csv:2: expected 3 fields as in the header, got 4"),
        ("time,x,y,z", [f"{i / 50},0.1,0.2,0.97,87" for i in range(5)], ("s", None, "g"),
         r"a.csv:2: expected 4 fields as in the header, got 5"),
    ],
)
def test_bad_csv_files(tmp_path, head, rows, opts, match):
    p = _write_csv(tmp_path / "a.csv", head, rows)
    with pytest.raises(InputError, match=match) as e:
        accel_csv.read_csv(p, *opts)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    "head, row, match",
    [
        (",format", "w.csv,wearable,P1,PC,,,,fit", r"manifest.csv:2: expected format e4 or csv, got 'fit'"),
        (",format,time_unit,accel_unit", "w.csv,wearable,P1,PC,,,,csv,min,g", r":2: expected time_unit s, ms, us, ns"),
        (",format,time_unit,accel_unit", "w.csv,wearable,P1,PC,,,,csv,s,mg", r":2: expected accel_unit g or m/s\^2"),
        (",format,accel_unit", "w.csv,wearable,P1,PC,,,,csv,g", r":2: expected exactly one of time_unit"),
        (",format,rate_hz,time_unit,accel_unit", "w.csv,wearable,P1,PC,,,,csv,50,s,g", r"exactly one of"),
        (",format,rate_hz,accel_unit", "w.csv,wearable,P1,PC,,,,csv,-5,g", r":2: expected rate_hz > 0"),
        (",format,accel_unit", "e4,wearable,P1,PC,,,,e4,g", r":2: expected time_unit, rate_hz and accel_unit empty"),
        (",format", "cam,camera,P1,PC,,,,csv", r":2: expected format, .* empty on a camera row"),
        (",format,rate_hz,accel_unit", "nope.csv,wearable,P1,PC,,,,csv,32,g", r":2: expected an accelerometer CSV file .*got no .*nope.csv"),
        (",colour", "e4,wearable,P1,PC,,,,red", r"manifest.csv:1: expected the header .*optionally any of format"),
        (",format,format", "e4,wearable,P1,PC,,,,e4,e4", r"manifest.csv:1: expected the header"),
    ],
)
def test_bad_manifest_options(tmp_path, head, row, match):
    (tmp_path / "e4").mkdir()
    (tmp_path / "e4" / "ACC.csv").write_text("x")
    (tmp_path / "cam").mkdir()
    (tmp_path / "w.csv").write_text("x")
    (tmp_path / "manifest.csv").write_text(f"{MAN}{head}\n{row}\n")
    with pytest.raises(InputError, match=match):
        manifest.read(tmp_path / "manifest.csv", tmp_path, ACTIVITIES, 30.0)


def test_one_recording_keeps_its_options(tmp_path):
    (tmp_path / "w.csv").write_text("x")
    (tmp_path / "manifest.csv").write_text(
        f"{MAN},format,rate_hz,accel_unit\nw.csv,wearable,P1,PC,0,10,,csv,50,g\nw.csv,wearable,P1,TV,10,,,csv,25,g\n")
    with pytest.raises(InputError, match=r"manifest.csv:3: expected recording 'w.csv' to keep the format"):
        manifest.read(tmp_path / "manifest.csv", tmp_path, ACTIVITIES, 30.0)


@pytest.mark.parametrize("unit", ["ns", "s"])
def test_a_time_column_in_another_unit_says_so(tmp_path, unit):
    rows = [f"{1_600_000_000_000 + 20 * i},0,0,1" for i in range(200)]  # milliseconds, 50 Hz
    path = _write_csv(tmp_path / "a.csv", "time,x,y,z", rows)
    with pytest.raises(InputError, match=rf"a.csv: expected a time column in {unit} giving 1-10,000 samples "
                                         r"a second, got .* Hz: is the manifest's time_unit"):
        accel_csv.read_csv(path, unit, None, "g")
    assert accel_csv.read_csv(path, "ms", None, "g").rate_hz == pytest.approx(50.0)


def test_one_bad_timestamp_is_named_by_its_line_and_huge_values_are_refused(tmp_path):
    rows = [f"{i / 50:.3f},0,0,1" for i in range(3000)] + ["100000.0,0,0,1"]
    path = _write_csv(tmp_path / "a.csv", "time,x,y,z", rows)
    with pytest.raises(InputError, match=r"a.csv:3002: expected samples at most 1 s apart"):
        accel_csv.read_csv(path, "s", None, "g")
    path = _write_csv(tmp_path / "b.csv", "x,y,z", ["0,0,1", "1e300,0,1"])
    with pytest.raises(InputError, match=r"b.csv:3: expected x, y, z that fit a float32"):
        accel_csv.read_csv(path, "", 32.0, "g")


def test_an_implausible_unit_is_warned_of_not_guessed(tmp_path, monkeypatch):
    said: list[str] = []
    monkeypatch.setattr(e4, "warn", said.append)  # the rule both readers share
    g = _counts(640, 32.0) / 64  # about 1 g
    as_g = _write_csv(tmp_path / "g.csv", "x,y,z", [f"{a},{b},{z}" for a, b, z in g])
    as_ms2 = _write_csv(tmp_path / "ms2.csv", "x,y,z", [f"{a * G},{b * G},{z * G}" for a, b, z in g])
    accel_csv.read_csv(as_g, "", 32.0, "g")
    accel_csv.read_csv(as_ms2, "", 32.0, "m/s^2")
    assert said == []
    wrong = accel_csv.read_csv(as_ms2, "", 32.0, "g")  # read as labelled: the unit is never guessed
    assert len(said) == 1 and "ms2.csv: the median |a| is 10.4 g read as the manifest's accel_unit g" in said[0]
    assert "is the file in m/s^2?" in said[0]
    assert np.median(np.abs(wrong.xyz_g[:, 2])) == pytest.approx(G, rel=1e-3)
    accel_csv.read_csv(as_g, "", 32.0, "m/s^2")
    assert "is the file in g, or was gravity removed?" in said[1]


@pytest.mark.parametrize("header, preamble", [
    ("Accelerometer X,Accelerometer Y,Accelerometer Z", ["------------ Data File Created By ActiGraph", "Start Time 10:00:00", "--------------------------------------------------"]),  # ActiLife RAW
    ("x-axis (g),y-axis (g),z-axis (g)", []),  # MetaWear
    ("Acceleration x (m/s^2),Acceleration y (m/s^2),Acceleration z (m/s^2)", []),  # phyphox
    ("accelerometerAccelerationX(G),accelerometerAccelerationY(G),accelerometerAccelerationZ(G)", []),  # SensorLog
    ('"x", "y", "z"', []),  # quoted, a space after each comma
])
def test_device_exports_read_with_their_own_column_names_and_preamble(tmp_path, header, preamble):
    # every one of these stopped at line 1: "expected a x column named x or ax or acc_x"
    rows = [f"{0.01 * i:.2f},0.20,0.97" for i in range(64)]
    p = _write_csv(tmp_path / "a.csv", "\n".join([*preamble, header]), rows)
    acc = accel_csv.read_csv(p, "", 32.0, "g")
    assert acc.xyz_g.shape == (64, 3)
    assert np.allclose(acc.xyz_g[:, 0], [0.01 * i for i in range(64)], atol=1e-6)  # x is column 1
    assert np.allclose(acc.xyz_g[:, 1:], [0.20, 0.97])


def test_errors_after_a_preamble_name_the_files_own_lines(tmp_path):
    p = _write_csv(tmp_path / "a.csv", "Serial: X1\nRate 32 Hz\ntime,x,y,z", ["0,1,2,3", "0.1,1,oops,3"])
    with pytest.raises(InputError, match=r"a.csv:5: expected numbers"):
        accel_csv.read_csv(p, "s", None, "g")


@pytest.mark.parametrize("head, rows, opts, match", [
    # epoch seconds: the two times used to print alike (1.71438722e+09 s after 1.71438722e+09 s)
    ("time,x,y,z", [f"{1714387215 + i / 32:.5f},0,0,1" for i in range(40)] + ["1714387221.00000,0,0,1"],
     ("s", None, "g"), r"a.csv:42: expected samples at most 1 s apart, got 1714387221.000 s after "
     r"1714387216.219 s \(\+4.78 s\)"),
    ("time;x;y;z", ["0,000;0,1;0,2;0,95"], ("s", None, "g"), r"a.csv:2: .*a decimal comma\?"),
    ("time,x,y,z", ["2024-04-29T10:00:00,0.1,0.2,0.9"], ("s", None, "g"), r"a.csv:2: .*give rate_hz"),
    ("foo,bar", ["1,2"], ("", 32.0, "g"), r"a.csv:1: expected an x column .*lines before a header are skipped"),
])
def test_csv_messages_say_what_to_change(tmp_path, head, rows, opts, match):
    with pytest.raises(InputError, match=match):
        accel_csv.read_csv(_write_csv(tmp_path / "a.csv", head, rows), *opts)
