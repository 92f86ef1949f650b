"""Where variants run: ``inline`` (this process, one at a time), ``local`` (worker processes)
or ``ray`` (Ray tasks, on this machine or a cluster). Each is a ``submit(args) -> handle`` and a
``wait(handles) -> finished handles`` pair; the sweep keeps as many in flight as there are
workers, so the variants in flight are the ones running and the progress bar can name them."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
from collections.abc import Callable
from typing import Any

from approach_rl.errors import ApproachRLError

from .variant import run_variant

RAY_MISSING = ("--executor ray needs Ray, an optional extra: pip install 'approach-rl[ray]' "
               "(or pip install 'ray>=2.9,<3')")


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class Inline:
    """This process, one variant at a time (tests, debugging)."""

    slots = 1

    def __init__(self, fn: Callable[..., dict] = run_variant) -> None:
        self.fn = fn

    def submit(self, args: tuple) -> Any:
        return _Done(self.fn(*args))

    def wait(self, handles: list[Any]) -> list[tuple[Any, dict]]:
        return [(h, h.result) for h in handles]

    def close(self) -> None:
        pass


class _Done:
    def __init__(self, result: dict) -> None:
        self.result = result


class Local:
    """``workers`` spawned processes, each with ``cores // workers`` torch threads (spawn, not
    fork: torch's thread pools do not survive a fork)."""

    def __init__(self, workers: int, fn: Callable[..., dict] = run_variant) -> None:
        self.slots = workers
        self.threads = max(1, cores() // workers)
        self.fn = fn
        self.pool = cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))

    def submit(self, args: tuple) -> cf.Future:
        return self.pool.submit(self.fn, *args, self.threads)

    def wait(self, handles: list[cf.Future]) -> list[tuple[Any, dict]]:
        done, _ = cf.wait(handles, return_when=cf.FIRST_COMPLETED)
        return [(f, _result(f)) for f in done]

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


def _result(f: cf.Future) -> dict:
    try:
        return f.result()
    except Exception as exc:  # noqa: BLE001 - a worker that died (killed, out of memory)
        return {"id": None, "error": f"worker died: {type(exc).__name__}: {exc}"}


class Ray:
    """Each variant a Ray task asking for ``cpus`` CPUs (and ``gpus`` GPUs). ``address``:
    ``auto`` or ``HOST:PORT`` joins a running cluster; ``None`` starts a local instance limited
    to this machine's CPUs."""

    def __init__(self, address: str | None, cpus: int, gpus: float = 0.0,
                 fn: Callable[..., dict] = run_variant) -> None:
        try:
            import ray
        except ImportError:
            raise ApproachRLError(RAY_MISSING) from None
        self.ray = ray
        if not ray.is_initialized():
            kw: dict[str, Any] = {} if address else {"num_cpus": cores()}
            ray.init(address=address, include_dashboard=False, log_to_driver=False,
                     configure_logging=False, **kw)
        total = int(ray.cluster_resources().get("CPU", cores()))
        self.slots = max(1, total // cpus)
        self.threads = cpus
        self.remote = ray.remote(num_cpus=cpus, num_gpus=gpus, max_retries=0)(fn)

    def submit(self, args: tuple) -> Any:
        return self.remote.remote(*args, self.threads)

    def wait(self, handles: list[Any]) -> list[tuple[Any, dict]]:
        done, _ = self.ray.wait(handles, num_returns=1)
        out = []
        for h in done:
            try:
                out.append((h, self.ray.get(h)))
            except Exception as exc:  # noqa: BLE001 - a task whose worker died
                out.append((h, {"id": None, "error": f"ray task failed: {type(exc).__name__}: {exc}"}))
        return out

    def close(self) -> None:
        pass  # the caller's Ray session outlives the sweep (a notebook, a second sweep)
