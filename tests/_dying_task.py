"""A task for the Local executor's tests: it must be importable by a spawned worker."""

from __future__ import annotations

import os
import time


def task(i: int, threads: int) -> dict:
    if i == 1:
        os._exit(9)  # a worker killed mid-sweep (out of memory, kill -9)
    time.sleep(0.2 * (i == 0))
    return {"id": i, "error": None}


def slow_task(folder: str, i: int, threads: int) -> dict:
    """Writes its pid, sleeps, then marks itself done: a task still running when the sweep
    that started it is killed."""
    from pathlib import Path

    Path(folder, f"pid{i}").write_text(str(os.getpid()))
    time.sleep(2.0)
    Path(folder, f"done{i}").write_text("1")
    return {"id": i, "error": None}


def parent(folder: str) -> None:
    """A sweep's parent: two workers, one busy with slow_task, then it waits to be killed."""
    import functools
    import sys

    from approach_rl import executors

    ex = executors.make("local", functools.partial(slow_task, folder), workers=2, tasks=2)
    ex.submit((0,))
    time.sleep(1.0)
    print(" ".join(str(p) for p in ex.pool._processes), flush=True)
    sys.stdout.close()
    time.sleep(60)
