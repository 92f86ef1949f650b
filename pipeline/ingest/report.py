"""The closing tables: windows per participant x activity, and what was dropped and why."""

from __future__ import annotations

import re
from collections import Counter

from approach_rl.console import console
from rich.table import Table


def _natural(s: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s)]


def print_summary(out: dict, activities: tuple[str, ...]) -> None:
    for w in out.values():
        counts = Counter(zip(w.participant, w.y, strict=False))
        table = Table(title=f"{w.modality}: {len(w)} windows", show_footer=True)
        table.add_column("participant", footer="total")
        totals = Counter(w.y)
        for i, a in enumerate(activities):
            table.add_column(a, justify="right", footer=str(totals[i]))
        table.add_column("total", justify="right", footer=str(len(w)))
        for p in sorted(set(w.participant), key=_natural):
            row = [counts[(p, i)] for i in range(len(activities))]
            table.add_row(p, *map(str, row), str(sum(row)))
        console.print(table)
    dropped = Table(title="dropped")
    dropped.add_column("modality")
    dropped.add_column("reason")
    dropped.add_column("count", justify="right")
    for w in out.values():
        for reason, n in sorted(w.dropped.items()):
            dropped.add_row(w.modality, reason, str(n))
    if dropped.row_count:
        console.print(dropped)
    else:
        console.print("dropped: nothing")
