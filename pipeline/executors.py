"""Where independent tasks run (a sweep's variants, the units grid's (pair, fold) fits):
``inline`` (this process, one at a time), ``local`` (worker processes) or ``ray`` (Ray tasks,
on this machine or a cluster). Each runs one function ``fn(*args, threads)`` and is a
``submit(args) -> handle`` and ``wait(handles) -> finished handles`` pair; callers keep as many
in flight as there are ``slots``, so the tasks in flight are the ones running and a progress
bar can name them."""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import multiprocessing
import os
import re
import socket
from collections.abc import Callable, Iterator
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from approach_rl.console import warn
from approach_rl.errors import ApproachRLError, ConfigError

KINDS = ("local", "ray", "inline")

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

    def __init__(self, fn: Callable[..., dict]) -> None:
        self.fn = fn

    def submit(self, args: tuple) -> Any:
        return _Done(self.fn(*args, 0))  # 0: keep this process's thread settings

    def wait(self, handles: list[Any]) -> list[tuple[Any, dict]]:
        return [(h, h.result) for h in handles]

    def close(self, abort: bool = False) -> None:
        pass


class _Done:
    def __init__(self, result: dict) -> None:
        self.result = result


BLAS_THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Read once, when a worker imports numpy: set before it starts. Left unset, each worker's
OpenBLAS starts a thread per core, and two P2 workers on 2 cores ran their stages 1.6x slower
than one alone (1.1x with these set)."""


class Local:
    """``workers`` spawned processes, each with ``cores // workers`` torch and BLAS threads
    (spawn, not fork: torch's thread pools do not survive a fork)."""

    def __init__(self, fn: Callable[..., dict], workers: int, preload: tuple[str, ...] = ()) -> None:
        self.slots = workers
        self.threads = max(1, cores() // workers)
        self.fn = fn
        self.preload = (fn.__module__, *preload)
        self._start()

    def _start(self) -> None:
        self.pool = cf.ProcessPoolExecutor(self.slots, mp_context=multiprocessing.get_context("spawn"),
                                           initializer=_watch_parent, initargs=(os.getpid(),))
        # start every worker now, importing fn's module and ``preload`` (the stages' execute
        # steps, torch with them, ~3 s), while the caller prepares its tasks rather than after
        # the first submit
        for _ in range(self.slots):
            self._submit(_import, self.preload)

    def submit(self, args: tuple) -> cf.Future:
        try:
            return self._submit(_task, self.fn, *args, self.threads)
        except BrokenProcessPool:
            # a worker died (killed, out of memory): the pool refuses every later task, and the
            # tasks it held are reported as failed; a fresh pool runs the rest of the sweep
            self.pool.shutdown(wait=False, cancel_futures=True)
            self._start()
            return self._submit(_task, self.fn, *args, self.threads)

    def _submit(self, fn: Callable[..., Any], *args: Any) -> cf.Future:
        # the pool starts a worker in submit (while none is idle), with this process's
        # environment; a value the user set wins
        saved = {k: os.environ.get(k) for k in BLAS_THREADS}
        for k in BLAS_THREADS:
            os.environ.setdefault(k, str(self.threads))
        try:
            return self.pool.submit(fn, *args)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v

    def wait(self, handles: list[cf.Future]) -> list[tuple[Any, dict]]:
        done, _ = cf.wait(handles, return_when=cf.FIRST_COMPLETED)
        return [(f, _result(f)) for f in done]

    def close(self, abort: bool = False) -> None:
        """No wait: the workers exit (about 1 s, torch's teardown) while the caller writes its
        summary; the interpreter joins them before it exits. ``abort`` (an interrupt) ends the
        workers first: a worker mid-task would otherwise run its variant to the end while the
        interrupted sweep waited at exit, which once hung a Ctrl-C'd sweep for minutes. Their
        artifacts are written atomically, so a killed task leaves only temporary files, which
        the next run sweeps."""
        if abort:
            for proc in list(getattr(self.pool, "_processes", {}).values()):  # the pool's own table
                proc.terminate()
        self.pool.shutdown(wait=False, cancel_futures=True)


_BUSY = 0
"""Tasks this worker process is running (0 or 1): an orphaned worker exits only when idle."""
WATCH_SECONDS = 2.0
"""How often a local worker checks that the sweep that started it is still alive."""


def _watch_parent(parent: int) -> None:
    """A worker's initializer: a thread that ends the worker once the sweep that started it has
    died (SIGKILL leaves the pool's workers behind, idle and holding memory, for good) and no
    task is running. A task running then is finished first: its variant's files stay whole."""
    import threading
    import time

    def watch() -> None:
        while True:
            time.sleep(WATCH_SECONDS)
            if os.getppid() != parent and not _BUSY:
                os._exit(0)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def _task(fn: Callable[..., Any], *args: Any) -> Any:
    global _BUSY
    _BUSY += 1
    try:
        return fn(*args)
    finally:
        _BUSY -= 1


def _import(modules: tuple[str, ...]) -> None:
    for m in modules:
        importlib.import_module(m)


def _result(f: cf.Future) -> dict:
    try:
        return f.result()
    except Exception as exc:  # noqa: BLE001 - a worker that died (killed, out of memory)
        return {"id": None, "error": f"worker died: {type(exc).__name__}: {exc}"}


ASKED_BY = ("--cpus-per-variant", "--device cuda")
"""What sets a Ray task's CPUs and GPU, as its errors name them (the sweep's flags by default)."""


class Ray:
    """Each variant a Ray task asking for ``cpus`` CPUs (and ``gpus`` GPUs). ``address``:
    ``auto`` or ``HOST:PORT`` joins a running cluster; ``None`` starts a local instance limited
    to this machine's CPUs."""

    def __init__(self, fn: Callable[..., dict], address: str | None, cpus: int, gpus: float = 0.0,
                 asked_by: tuple[str, str] = ASKED_BY) -> None:
        """``asked_by``: what set the CPUs and the GPU, as an error should name them."""
        try:
            import ray
        except ImportError:
            raise ApproachRLError(RAY_MISSING) from None
        self.ray = ray
        if not ray.is_initialized():
            # "local": a new instance even where `ray start` left one running (ray.init() would
            # join it, and then refuses num_cpus)
            kw: dict[str, Any] = {} if address else {"num_cpus": cores()}
            _check_reachable(address)
            try:
                ray.init(address=address or "local", include_dashboard=False, log_to_driver=False,
                         configure_logging=False, **kw)
            except ConnectionError as exc:
                raise ApproachRLError(
                    f"--address {address}: no Ray cluster answered ({str(exc).splitlines()[0]}); start one "
                    "with `ray start --head`, or leave --address out for a local instance") from None
        have = ray.cluster_resources()
        total = int(have.get("CPU", cores()))
        for what, asked, flag in (("CPU", cpus, f"{asked_by[0]} {cpus}"), ("GPU", gpus, asked_by[1])):
            if asked > have.get(what, 0):
                # a task asking for more than the cluster has is never scheduled: the sweep
                # would wait without a word (Ray's "infeasible" warning goes to its own log)
                msg = (f"{flag}: each task asks for {asked:g} {what}(s) and the Ray "
                       f"{'cluster' if address else 'instance on this machine'} has {have.get(what, 0):g}")
                if not address:
                    raise ConfigError(msg + f"; ask for at most {have.get(what, 0):g}, or join a larger "
                                      "cluster with --address")
                warn(msg + ": its tasks wait until the cluster grows (an autoscaler may add nodes)")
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

    def close(self, abort: bool = False) -> None:
        pass  # the caller's Ray session outlives the sweep (a notebook, a second sweep)


REACH_TIMEOUT_S = 5.0
"""How long a HOST:PORT address may take to accept a connection: Ray itself retries a head that
does not answer for minutes, printing a warning every 30 s."""


def _check_reachable(address: str | None) -> None:
    """A ``HOST:PORT`` address that accepts no TCP connection is one line, at once."""
    m = re.fullmatch(r"([\w.\-]+|\[[0-9a-fA-F:]+\]):(\d+)", address or "")
    if m is None:  # None, "auto", "local", ray:// client addresses: Ray's own handling
        return
    host, port = m.group(1).strip("[]"), int(m.group(2))
    try:
        socket.create_connection((host, port), timeout=REACH_TIMEOUT_S).close()
    except OSError as exc:
        raise ApproachRLError(
            f"--address {address}: nothing answered there within {REACH_TIMEOUT_S:g} s ({exc.strerror or exc}); "
            "is it the head's address and port (`ray start --head --port`), and is the head running?") from None


def make(kind: str, fn: Callable[..., dict], *, workers: int = 0, tasks: int | None = None,
         address: str | None = None, cpus: int = 1, gpus: float = 0.0,
         preload: tuple[str, ...] = (), asked_by: tuple[str, str] = ASKED_BY,
         ) -> Inline | Local | Ray:
    """The executor named ``kind`` running ``fn``; ``workers`` 0 is one per core, and never more
    than there are ``tasks``. Local workers import ``preload`` as they start."""
    if kind == "local":
        n = workers or cores()
        return Local(fn, max(1, min(n, tasks)) if tasks else n, preload)
    if kind == "inline":
        return Inline(fn)
    if kind == "ray":
        return Ray(fn, address, cpus, gpus, asked_by)
    raise ConfigError(f"--executor: expected {', '.join(KINDS)}, got {kind!r}")


def run_all(executor: Inline | Local | Ray, tasks: list[tuple], names: list[str] | None = None,
            on_change: Callable[[list[str]], None] | None = None) -> Iterator[tuple[int, dict]]:
    """Every task on ``executor``, ``executor.slots`` in flight at a time; yields (task index,
    result) as each finishes and calls ``on_change`` with the running tasks' names whenever
    they change. Closes the executor at the end (or on an interrupt)."""
    names = names or [str(i) for i in range(len(tasks))]
    queue = list(range(len(tasks)))
    inflight: dict[Any, int] = {}
    try:
        while queue or inflight:
            while queue and len(inflight) < executor.slots:
                i = queue.pop(0)
                if on_change is not None:
                    on_change([*(names[j] for j in inflight.values()), names[i]])
                inflight[executor.submit(tasks[i])] = i
            for handle, r in executor.wait(list(inflight)):
                i = inflight.pop(handle)
                if on_change is not None:
                    on_change([names[j] for j in inflight.values()])
                yield i, r
    except BaseException:  # an interrupt (or an error here): end the tasks still running
        executor.close(abort=True)
        raise
    executor.close()
