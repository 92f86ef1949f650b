from __future__ import annotations

import pytest
from approach_rl import ACTIVITIES
from approach_rl.errors import InputError, MissingArtifactError
from approach_rl.ingest import manifest

HEAD = "recording,modality,participant,activity,start_s,end_s,fps\n"


@pytest.fixture
def raw(tmp_path):
    (tmp_path / "e4 P1").mkdir()
    (tmp_path / "e4 P1" / "ACC.csv").write_text("x")
    (tmp_path / "cam").mkdir()
    return tmp_path


def _read(raw, body: str, head: str = HEAD):
    (raw / "manifest.csv").write_text(head + body)
    return manifest.read(raw / "manifest.csv", raw, ACTIVITIES, 30.0)


def test_valid_rows(raw):
    segs = _read(raw, "e4 P1,wearable,P1,coffee,0,60,\ne4 P1,Wearable,P1,IRON,60,,\ncam,camera,P1,TV,,,15\n\n")
    assert [s.activity for s in segs] == [3, 4, 2]
    assert segs[0].end_s == 60.0 and segs[1].end_s is None and segs[1].start_s == 60.0
    assert segs[2].fps == 15.0 and segs[0].fps == 30.0 and segs[2].line == 4


def test_missing_manifest(tmp_path):
    with pytest.raises(MissingArtifactError, match=r"manifest.csv not found: .*approach-rl synth"):
        manifest.read(tmp_path / "manifest.csv", tmp_path, ACTIVITIES, 30.0)


@pytest.mark.parametrize(
    "body, head, match",
    [
        ("", "", r"manifest.csv:1: expected the header recording,modality,.*got an empty file"),
        ("e4 P1,wearable,P1,PC,0,60,\n", "recording,participant,activity\n", r"manifest.csv:1: expected the header"),
        ("", HEAD, r"manifest.csv:2: expected at least one segment row, got none"),
        ("e4 P1,wearable,P1,PC,0,60\n", HEAD, r"manifest.csv:2: expected 7 fields, got 6"),
        ("e4 P1,wearable,P1,Sleep,0,60,\n", HEAD, r"manifest.csv:2: expected an activity in PC, Phone, TV, Coffee, Iron, Couch, got 'Sleep'"),
        ("e4 P1,imu,P1,PC,0,60,\n", HEAD, r"manifest.csv:2: expected modality wearable or camera, got 'imu'"),
        ("e4 P1,wearable,,PC,0,60,\n", HEAD, r"manifest.csv:2: expected a participant id"),
        ("e4 P1,wearable,P1,PC,zero,60,\n", HEAD, r"manifest.csv:2: expected a number for start_s, got 'zero'"),
        ("e4 P1,wearable,P1,PC,60,10,\n", HEAD, r"manifest.csv:2: expected end_s > start_s, got 60.0 .. 10.0"),
        ("cam,camera,P1,PC,,,0\n", HEAD, r"manifest.csv:2: expected fps > 0, got 0.0"),
        ("nope,wearable,P1,PC,,,\n", HEAD, r"manifest.csv:2: expected an E4 export folder holding ACC.csv, got no .*nope"),
        ("e4 P1,wearable,P1,PC,,,\nmissing cam,camera,P1,PC,,,\n", HEAD, r"manifest.csv:3: expected an OpenPose --write_json folder, got no .*missing cam"),
        ("e4 P1,wearable,P1,PC,0,60,\ne4 P1,wearable,P1,TV,50,90,\n", HEAD, r"manifest.csv:3: expected segments of 'e4 P1' not to overlap, got an overlap with line 2"),
        ("e4 P1,wearable,P1,PC,0,,\ne4 P1,wearable,P1,TV,50,90,\n", HEAD, r"manifest.csv:3: expected segments of 'e4 P1' not to overlap"),
        ("e4 P1,wearable,P1,PC,0,60,\ne4 P1,wearable,P2,TV,60,90,\n", HEAD, r"manifest.csv:3: expected recording 'e4 P1' to keep participant 'P1'"),
        # one file under two spellings: the per-recording checks would see two recordings
        ("e4 P1,wearable,P1,PC,,,\n./e4 P1/,wearable,P2,TV,,,\n", HEAD,
         r"manifest.csv:3: expected recording './e4 P1/' to be written 'e4 P1' as on line 2: both name .*ACC.csv"),
        ("e4 P1,wearable,P1,PC,0,60,\ne4 P1/ACC.csv,wearable,P1,TV,60,,\n", HEAD,
         r"manifest.csv:3: expected recording 'e4 P1/ACC.csv' to be written 'e4 P1'"),
        # a camera recording's seconds become frames at its fps: two rates, frames under two labels
        ("cam,camera,P1,TV,0,10,10\ncam,camera,P1,PC,10,,5\n", HEAD,
         r"manifest.csv:3: expected recording 'cam' to keep the format, options and fps of line 2"),
    ],
)
def test_malformed_manifest(raw, body, head, match):
    with pytest.raises(InputError, match=match):
        _read(raw, body, head)


def test_a_missing_recording_names_the_likely_slip(raw):
    (raw / "lower").mkdir()
    (raw / "lower" / "acc.csv").write_text("x")
    (raw / "cam" / "f_000000000000_keypoints.json").write_text("{}")
    cases = {
        "e4 P2,wearable,P1,PC,,,\n": r"got no .*e4 P2 \(did you mean 'e4 P1'\?\)",
        "e4\\P1,wearable,P1,PC,,,\n": r"got no .* \(write / between folders, not \\\)",
        "lower,wearable,P1,PC,,,\n": r"got .*lower holding no ACC.csv \(it holds acc.csv: rename it ACC.csv\)",
        "cam/f_000000000000_keypoints.json,camera,P1,PC,,,\n":
            r"OpenPose --write_json folder, got the file .*keypoints.json: point recording at the folder",
    }
    for body, match in cases.items():
        with pytest.raises(InputError, match=r"manifest.csv:2: expected .*" + match):
            _read(raw, body)
    # format csv wants the file itself: a folder is not fixed by renaming what is in it
    with pytest.raises(InputError, match=r"expected an accelerometer CSV file \(format csv\), got the folder "
                                         r".*lower: point recording at the CSV file in it"):
        _read(raw, "lower,wearable,P1,PC,,,,csv,32,g\n",
              HEAD.replace("\n", ",format,rate_hz,accel_unit\n"))


def test_one_file_reached_through_links_is_one_recording(raw):
    # git-annex and DVC trees link each file to a store: a folder row and an ACC.csv row, or
    # two folders, can name one file
    store = raw / "store"
    store.mkdir()
    (store / "acc").write_text("x")
    for name in ("a", "b"):
        (raw / name).mkdir()
        (raw / name / "ACC.csv").symlink_to(store / "acc")
    with pytest.raises(InputError, match=r"manifest.csv:3: expected recording 'b' to be written 'a'"):
        _read(raw, "a,wearable,P1,PC,,,\nb,wearable,P2,TV,,,\n")
    with pytest.raises(InputError, match=r"manifest.csv:3: expected recording 'a/ACC.csv' to be written 'a'"):
        _read(raw, "a,wearable,P1,PC,0,60,\na/ACC.csv,wearable,P1,TV,60,,\n")
    (raw / "c").mkdir()
    (raw / "c" / "ACC.csv").hardlink_to(store / "acc")
    with pytest.raises(InputError, match=r"manifest.csv:3: expected recording 'c' to be written 'a'"):
        _read(raw, "a,wearable,P1,PC,,,\nc,wearable,P2,TV,,,\n")
    assert len(_read(raw, "a,wearable,P1,PC,,,\ne4 P1,wearable,P2,TV,,,\n")) == 2  # two files: fine


def test_a_header_or_row_slip_says_what_it_is(raw):
    with pytest.raises(InputError, match=r"manifest.csv:1: .*got recording;modality.* \(the columns are separated by ';'"):
        _read(raw, "e4 P1;wearable;P1;PC;;;\n", HEAD.replace(",", ";"))
    with pytest.raises(InputError, match=r"manifest.csv:1: .*\(a comma ends the line: remove it"):
        _read(raw, "e4 P1,wearable,P1,PC,,,,\n", HEAD.replace("\n", ",\n"))
    with pytest.raises(InputError, match=r"manifest.csv:2: expected 8 fields, got 7 \(a row leaves an optional "
                                         r"column empty with a comma: 7 commas a row\)"):
        _read(raw, "e4 P1,wearable,P1,PC,,,\n", HEAD.replace("\n", ",format\n"))
