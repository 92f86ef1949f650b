"""``disengagement.csv``: one Affectiva score (0-100) per participant x activity x distance."""

from __future__ import annotations

import csv
import io

import numpy as np

TABLE1_RANGES: dict[str, dict[float, tuple[float, float]]] = {
    "PC": {1.5: (0.30, 0.92), 2.5: (0.22, 0.99)},
    "Phone": {1.5: (0.14, 0.29), 2.5: (0.51, 0.65)},
    "TV": {1.5: (0.31, 0.91), 2.5: (0.05, 0.90)},
    "Coffee": {1.5: (0.22, 0.79), 2.5: (0.51, 1.00)},
    "Iron": {1.5: (0.13, 0.36), 2.5: (0.06, 0.44)},
    "Couch": {1.5: (0.31, 0.88), 2.5: (0.28, 0.90)},
}
"""The paper's Table 1 (near range = videos from 1.5 m, far range = 2.5 m), as fractions."""

DISTANCES_M = (1.5, 2.5)


def scores(rng: np.random.Generator, participants: list[str]) -> list[tuple[str, str, float, int]]:
    """Rows ``(participant, activity, distance_m, score)``.

    Each group's scores are drawn uniformly and stretched so that the group's minimum and
    maximum land on Table 1's range (to the integer rounding of the 0-100 scale); with one
    participant the single score is the range's midpoint.
    """
    rows = []
    for activity, by_distance in TABLE1_RANGES.items():
        for d in DISTANCES_M:
            lo, hi = by_distance[d]
            u = rng.random(len(participants))
            if len(participants) > 1:
                span = u.max() - u.min()
                u = (u - u.min()) / span if span > 0 else np.linspace(0, 1, len(u))
            else:
                u = np.array([0.5])
            for p, v in zip(participants, u, strict=False):
                rows.append((p, activity, d, int(round(100 * (lo + v * (hi - lo))))))
    return rows


def to_csv(rows: list[tuple[str, str, float, int]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["participant", "activity", "distance_m", "disengagement"])
    w.writerows(rows)
    return buf.getvalue()
