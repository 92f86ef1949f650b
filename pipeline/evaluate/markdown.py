"""DataFrames as markdown tables: ``x`` with its interval in one cell, the paper and the
difference beside it."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # annotations only: the runner's headline formatting needs no pandas
    import pandas as pd

_SUFFIXES = ("_lo", "_hi", "_seeds_lo", "_seeds_hi")


def number(v: Any, digits: int = 2, blank: str = "") -> str:
    """``v`` to ``digits`` decimals; ``blank`` for a missing or NaN value."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return blank
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def rate_digits(v: Any, digits: int = 1) -> int:
    """``digits``, or as many more decimals (up to 4 in all) as it takes not to print a rate
    of 99.98% as "100.0" or 0.02% as "0.0": two failures in 9,000 must not read as none."""
    while isinstance(v, float) and 0 < v < 100 and float(f"{v:.{digits}f}") in (0.0, 100.0) and digits < 4:
        digits += 1
    return digits


def percent(v: Any, digits: int = 1, blank: str = "n/a") -> str:
    """A rate in %, to :func:`rate_digits` decimals."""
    return number(v, rate_digits(v, digits), blank)


def _digits(name: str) -> int:
    return 1 if name.endswith("_pct") else 2 if name.endswith("_m") else 3


def with_interval(value: Any, lo: Any, hi: Any, digits: int, blank: str = "") -> str:
    """``value [lo, hi]``, or the value alone where it has no interval (``blank`` where it is
    missing)."""
    text, low = number(value, digits), number(lo, digits)
    return f"{text} [{low}, {number(hi, digits)}]" if text and low else (text or blank)


def md_table(df: pd.DataFrame, *, digits: int | None = None) -> str:
    """A pipe table; ``x``, ``x_lo``, ``x_hi`` become one cell ``x [lo, hi]``. Decimals follow
    each column's unit (``_pct`` rates by :func:`rate_digits`), or each row's where the table
    lists them in ``df.attrs["row_digits"]`` (a table whose rows are different figures)."""
    row_digits = df.attrs.get("row_digits")
    cols = list(df.columns)
    shown = [c for c in cols if not c.endswith(_SUFFIXES)]
    headers, cells = [], []
    for c in shown:
        if c.startswith(("paper_", "diff_")):  # beside the column they refer to
            headers.append(c.split("_", 1)[0])
        else:
            headers.append(c)
    for i, (_, row) in enumerate(df.iterrows()):
        line = []
        for c in shown:
            base = c.split("_", 1)[1] if c.startswith(("paper_", "diff_")) else c
            d = digits if digits is not None else _digits(base)
            if c.startswith("paper_") or c == "paper":
                d = 2  # as the paper prints them
            elif row_digits is not None:
                d = row_digits[i]
            elif base.endswith("_pct") and not c.startswith("diff_"):
                # the interval's bounds too: 100.0 [99.96, 100.0], not [100.0, 100.0]
                d = max(rate_digits(row[c], d), *(rate_digits(row.get(f"{c}{b}"), d) for b in ("_lo", "_hi")))
            text = number(row[c], d)
            if f"{c}_lo" in cols and text:
                text = with_interval(row[c], row[f"{c}_lo"], row[f"{c}_hi"], d)
                if f"{c}_seeds_lo" in cols and number(row[f"{c}_seeds_lo"], d):
                    text += f" (seeds [{number(row[f'{c}_seeds_lo'], d)}, {number(row[f'{c}_seeds_hi'], d)}])"
            if c.startswith("diff_") and text and not text.startswith("-"):
                text = "+" + text
            line.append(text)
        cells.append(line)
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in cells]
    return "\n".join(out)
