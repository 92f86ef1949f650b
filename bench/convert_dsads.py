"""Convert the UCI Daily and Sports Activities recordings into approach-rl's raw layout.

Source: "Daily and Sports Activities" (K. Altun, B. Barshan, Bilkent University), UCI Machine
Learning Repository id 256, CC BY 4.0: https://archive.ics.uci.edu/dataset/256. Eight subjects
performed 19 activities for 5 minutes each wearing five Xsens MTx units (torso, right arm, left
arm, right leg, left leg) sampled at 25 Hz. Each 5-minute recording is cut into 60 consecutive
5-s segments, ``data/a<NN>/p<P>/s<SS>.txt`` (activity 01-19, subject 1-8, segment 01-60), 125
lines of 45 comma-separated numbers: per unit (T, RA, LA, RL, LL, in that order) x, y, z
acceleration in m/s^2, then gyroscope and magnetometer (not used).

Writes ``OUT/manifest.csv`` and ``OUT/dsads/p<P>_a<NN>.csv`` (header ``x,y,z``): the 60
segments of one subject and activity put back end to end as one 300-s generic-CSV recording
(``format=csv``, ``rate_hz=25``, ``accel_unit=m/s^2``) of one unit's accelerometer (``--unit``,
default RA, the right arm). ``approach-rl ingest`` resamples them to 32 Hz. DSADS's activities
are not the paper's, so each kept activity fills one of the six label slots (``--map``, default
below); the slot names are labels only.

    python bench/convert_dsads.py SRC_DIR --out data/raw
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from collections import defaultdict
from pathlib import Path

RATE_HZ = 25.0
UNITS = ("T", "RA", "LA", "RL", "LL")
"""Column blocks of 9 (acc x, y, z, gyro x, y, z, mag x, y, z), in file order."""
DEFAULT_MAP = {"a08": "PC", "a04": "Phone", "a01": "TV", "a09": "Coffee", "a02": "Iron", "a03": "Couch"}
"""DSADS activity -> label slot. DSADS has no desk or hand tasks; the six are its daily
(non-sport) activities, less stairs and standing still in an elevator (from an arm that is
standing). Sitting (a01) is TV (seated, hand still), lying on the back (a03) Couch (reclined),
standing (a02) Iron (standing in one place), lying on the right side (a04) Phone (lying, a
second arm orientation), walking in a parking lot (a09) Coffee (walking to the machine), moving
around in an elevator (a08) PC (small, irregular arm and body motion)."""
SEGMENT = re.compile(r"^s(\d+)\.txt$")
MIN_ROWS = 1024 * 25 // 32 + 1
"""A recording shorter than one 32-s window is skipped (ingest would skip it anyway)."""


def read_segment(path: Path, col: int) -> list[tuple[float, float, float]]:
    rows = []
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            parts = line.split(",")
            if len(parts) != 45:
                raise SystemExit(f"{path}:{n}: expected 45 comma-separated fields, got {len(parts)}")
            try:
                rows.append(tuple(float(v) for v in parts[col:col + 3]))
            except ValueError:
                raise SystemExit(f"{path}:{n}: expected numbers, got {parts[col:col + 3]}") from None
    return rows


def convert(src: Path, out: Path, mapping: dict[str, str], unit: str) -> tuple[int, int]:
    col = 9 * UNITS.index(unit)
    groups: dict[tuple[str, str], list[tuple[int, Path]]] = defaultdict(list)
    for path in src.rglob("s*.txt"):
        m = SEGMENT.match(path.name)
        activity, subject = path.parent.parent.name, path.parent.name
        if m and re.fullmatch(r"a\d\d", activity) and re.fullmatch(r"p\d+", subject):
            groups[(subject, activity)].append((int(m.group(1)), path))
    if not groups:
        raise SystemExit(f"{src}: expected a<NN>/p<P>/s<SS>.txt files, found none")
    (out / "dsads").mkdir(parents=True, exist_ok=True)
    manifest = [["recording", "modality", "participant", "activity", "start_s", "end_s", "fps",
                 "format", "time_unit", "rate_hz", "accel_unit"]]
    subjects = set()
    for (subject, activity), segments in sorted(groups.items()):
        if activity not in mapping:
            continue
        numbers = sorted(n for n, _ in segments)
        if numbers != list(range(1, len(numbers) + 1)):
            raise SystemExit(f"{src}/{activity}/{subject}: segments not numbered 1..{len(numbers)}: {numbers}")
        samples = [row for _, path in sorted(segments) for row in read_segment(path, col)]
        if len(samples) < MIN_ROWS:
            continue
        rec = f"dsads/{subject}_{activity}.csv"
        with open(out / rec, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["x", "y", "z"])
            w.writerows(samples)
        manifest.append([rec, "wearable", subject.upper(), mapping[activity], "", "", "", "csv", "", f"{RATE_HZ:g}", "m/s^2"])
        subjects.add(subject)
    with open(out / "manifest.csv", "w", newline="") as f:
        csv.writer(f).writerows(manifest)
    return len(subjects), len(manifest) - 1


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("src", type=Path, help="folder holding a<NN>/p<P>/s<SS>.txt (searched recursively)")
    ap.add_argument("--out", type=Path, default=Path("data/raw"))
    ap.add_argument("--unit", choices=UNITS, default="RA", help="which unit's accelerometer (default: %(default)s)")
    ap.add_argument("--map", default=",".join(f"{k}={v}" for k, v in DEFAULT_MAP.items()),
                    help="DSADS activity=label slot, comma-separated (default: %(default)s)")
    args = ap.parse_args(argv)
    mapping = dict(item.split("=", 1) for item in args.map.split(","))
    n_sub, n_rec = convert(args.src, args.out, mapping, args.unit)
    print(f"convert_dsads: {n_rec} recordings of {n_sub} subjects -> {args.out / 'manifest.csv'}", file=sys.stderr)


if __name__ == "__main__":
    main()
