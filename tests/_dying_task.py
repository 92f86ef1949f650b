"""A task for the Local executor's tests: it must be importable by a spawned worker."""

from __future__ import annotations

import os
import time


def task(i: int, threads: int) -> dict:
    if i == 1:
        os._exit(9)  # a worker killed mid-sweep (out of memory, kill -9)
    time.sleep(0.2 * (i == 0))
    return {"id": i, "error": None}
