from __future__ import annotations

import numpy as np
import pytest
from approach_rl.errors import InputError
from approach_rl.ingest import e4

HEADER = "1680686620.000000, 1680686620.000000, 1680686620.000000\n32.000000, 32.000000, 32.000000\n"


def _acc(tmp_path, text: str):
    p = tmp_path / "ACC.csv"
    p.write_text(text)
    return p


def test_real_exports(e4_fixtures):
    flirt = e4.read_acc(e4_fixtures / "flirt-2019" / "ACC.csv")
    assert flirt.start_unix_s == 1560279825.0 and flirt.rate_hz == 32.0
    assert flirt.xyz_g.shape == (9998, 3) and flirt.xyz_g.dtype == np.float32
    np.testing.assert_allclose(flirt.xyz_g[0], np.array([-61, 25, 6]) / 64)
    msr = e4.read_acc(e4_fixtures / "msr2023" / "ACC.csv")
    assert msr.start_unix_s == 1680686620.0 and msr.xyz_g.shape == (117156, 3)
    assert np.abs(msr.xyz_g).max() <= 2.0  # +-2 g, 1/64 g per count


def test_values_in_g_are_warned_of_and_real_exports_are_not(tmp_path, e4_fixtures, monkeypatch):
    # an ACC.csv converted to g was read as 1/64 g counts without a word
    said: list[str] = []
    monkeypatch.setattr(e4, "warn", said.append)
    e4.read_acc(e4_fixtures / "flirt-2019" / "ACC.csv")
    e4.read_acc(e4_fixtures / "msr2023" / "ACC.csv")
    assert said == []
    e4.read_acc(_acc(tmp_path, HEADER + "-0.9531,0.3906,0.0938\n" * 64))
    assert len(said) == 1 and "ACC.csv: the median |a| is 0.0162 g read as the E4's counts of 1/64 g" in said[0]
    assert "are the values already in g?" in said[0]


def test_reads_folder_or_file(tmp_path):
    _acc(tmp_path, HEADER + "1,2,3\n-4,-5,-6\n")
    assert e4.acc_file(tmp_path) == tmp_path / "ACC.csv"
    acc = e4.read_acc(e4.acc_file(tmp_path))
    np.testing.assert_allclose(acc.xyz_g, np.array([[1, 2, 3], [-4, -5, -6]]) / 64)


@pytest.mark.parametrize("rate, n_out", [(64.0, 640), (16.0, 639)])
def test_resampled_to_32_hz(tmp_path, rate, n_out):
    t = np.arange(int(rate * 20)) / rate
    x = np.round(40 * np.sin(2 * np.pi * 0.5 * t)).astype(int)
    head = f"1.000000, 1.000000, 1.000000\n{rate:.6f}, {rate:.6f}, {rate:.6f}\n"
    _acc(tmp_path, head + "".join(f"{v},0,64\n" for v in x))
    acc = e4.read_acc(tmp_path / "ACC.csv")
    assert acc.rate_hz == rate and acc.xyz_g.shape == (n_out, 3)
    t32 = np.arange(n_out) / 32
    np.testing.assert_allclose(acc.xyz_g[:, 0], 40 / 64 * np.sin(2 * np.pi * 0.5 * t32), atol=0.05)
    np.testing.assert_allclose(acc.xyz_g[:, 2], 1.0)


def test_downsampling_averages_away_motion_faster_than_32_hz(tmp_path):
    """64 Hz counts alternating +40 / -40 (a 32 Hz vibration): averaged in pairs before the 32 Hz
    grid picks every other sample, which alone would read a constant 40 / 64 g."""
    x = np.where(np.arange(1280) % 2 == 0, 40, -40)
    _acc(tmp_path, "1.000000, 1.000000, 1.000000\n64.000000, 64.000000, 64.000000\n"
         + "".join(f"{v},0,64\n" for v in x))
    acc = e4.read_acc(tmp_path / "ACC.csv")
    np.testing.assert_allclose(acc.xyz_g[1:-1, 0], 0.0, atol=1e-6)


@pytest.mark.parametrize(
    "text, match",
    [
        ("", r"ACC.csv:1: expected the E4 header row .* got an empty file"),
        ("-34,-23,45\n-38,-21,47\n1,2,3\n", r"ACC.csv:1: expected the E4 header row .*were the two header rows stripped"),
        ("1680686620.000000, 1680686620.000000, 1680686620.000000\n", r"ACC.csv:2: expected the E4 sample-rate row"),
        ("1.000000, 1.000000, 1.000000\n0.000000, 0.000000, 0.000000\n1,2,3\n", r"ACC.csv:2: expected a sample rate > 0 Hz, got 0"),
        ("1.0, 1.0, 1.0\nrate, rate, rate\n1,2,3\n", r"ACC.csv:2: expected the E4 header row \(sample rate"),
        (HEADER, r"ACC.csv:3: expected accelerometer rows x,y,z after the header, got none"),
        (HEADER + "1,2,3\n4,x,6\n", r"ACC.csv:4: expected 3 numbers x,y,z, got '4,x,6'"),
        (HEADER + "1,2,3\n4,5\n7,8,9\n", r"ACC.csv:4: expected 3 values x,y,z, got 2"),
        (HEADER + "1,2,3\n4,5,6\n7,8,9,10\n", r"ACC.csv:5: expected 3 values x,y,z, got 4"),
        # a fourth value on every row: pandas would shift the axes into the row index
        (HEADER + "1,2,3,0\n4,5,6,0\n", r"ACC.csv:3: expected 3 values x,y,z, got 4"),
        (HEADER + "1,2,3\nnan,5,6\n", r"ACC.csv:4: expected 3 finite numbers x,y,z"),
        (HEADER + "1,2,3\n4,inf,6\n", r"ACC.csv:4: expected 3 finite numbers x,y,z"),
        (HEADER + "1,2,3\n4,5,1e300\n", r"ACC.csv:4: expected 3 finite numbers x,y,z"),
    ],
)
def test_bad_acc_files(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        e4.read_acc(_acc(tmp_path, text))


def test_a_zip_or_another_e4_file_says_what_to_point_at(tmp_path):
    import zipfile

    with zipfile.ZipFile(tmp_path / "session.zip", "w") as z:  # as E4 Connect downloads it
        z.writestr("ACC.csv", HEADER + "1,2,3\n")
    with pytest.raises(InputError, match=r"session.zip: expected an E4 export folder or its ACC.csv, got a zip archive: extract it"):
        e4.read_acc(tmp_path / "session.zip")
    (tmp_path / "BVP.csv").write_text("1680686620.000000\n64.000000\n-1.5\n")
    with pytest.raises(InputError, match=r"BVP.csv:1: expected the E4's ACC.csv \(three axes\), got a one-column file"):
        e4.read_acc(tmp_path / "BVP.csv")
