"""Where a sweep's work units run: in this process or a pool of local worker processes (the
default, :class:`Local`), or as tasks on a Ray cluster (:class:`RayTasks`, ``--executor ray``,
the ray extra).

A work unit is a call ``fn(*shared, *call)`` of a module-level function; its result comes
back to the driver, which alone writes files. So a Ray worker needs heave-gym installed, not
the driver's disk: what a unit reads from files travels with it (:func:`shipped`, written on
the worker by :func:`materialize`). The numbers do not depend on the executor: a unit's runs
are seeded by their own fields (:func:`heave_gym.simulation.episode_rngs`).

numba in workers: each worker process runs the kernels on one thread (a Ray task holds one
CPU; a local pool's workers share the machine's cores), and the compiled kernels are loaded
from numba's cache. With a cold cache the first task on a node compiles them while holding a
node-wide file lock (:func:`compile_lock`); the node's other workers wait for it and then load
what it wrote, so each node compiles at most once.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import multiprocessing
import os
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Local", "RayTasks", "TaskStats", "check_address", "compile_lock", "compile_once",
           "materialize", "shipped"]

#: tries of a Ray task whose worker process died (killed, out of memory, node lost); an
#: exception raised by the task itself is not retried (it would raise again)
RAY_RETRIES = 3


class Local:
    """Work units in this process (``workers`` ≤ 1 or one unit) or in ``workers`` spawned
    processes that end with their parent; results in the order of the calls."""

    remote = False

    def __init__(self, workers: int = 1) -> None:
        self.workers = workers

    def run(
        self, fn: Callable[..., Any], calls: Sequence[tuple], shared: tuple = ()
    ) -> Iterator[Any]:
        if self.workers <= 1 or len(calls) <= 1:
            for call in calls:
                yield fn(*shared, *call)
            return
        threads = max(1, (os.cpu_count() or 1) // self.workers)
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                 initializer=_local_worker,
                                 initargs=(os.getpid(), threads)) as pool:  # fmt: skip
            futures = [pool.submit(fn, *shared, *call) for call in calls]
            for future in futures:
                yield future.result()


def _local_worker(parent: int, threads: int) -> None:
    """A local worker's initializer: ``threads`` numba threads, no compile notice (its parent
    gave it), and the worker ends with its parent (:func:`orphan_watch`)."""
    import numba

    from heave_gym._jit import quiet_compile_notice

    numba.set_num_threads(threads)
    quiet_compile_notice()
    orphan_watch(parent)


def orphan_watch(parent: int, period: float = 0.5) -> None:
    """End this worker when its parent process ends (killed, say), instead of finishing a
    sweep nobody collects."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="orphan-watch").start()


@dataclass(frozen=True)
class TaskStats:
    """What a Ray task reports beside its result: where it ran, for how long, and the
    seconds it spent compiling the kernels (0: it found them in the node's cache)."""

    node: str
    pid: int
    seconds: float
    compiled: float


@dataclass
class RayTasks:
    """Work units as Ray tasks of ``cpus`` CPUs each, on the cluster at ``address`` (or
    ``RAY_ADDRESS``; neither: a local Ray started for the sweep, of ``num_cpus`` CPUs, and
    stopped after it); results in the order they finish. A task whose worker dies is rerun
    (:data:`RAY_RETRIES`). ``stats`` holds a :class:`TaskStats` per finished task."""

    address: str | None = None
    cpus: float = 1.0
    num_cpus: int | None = None
    stats: list[TaskStats] = field(default_factory=list)
    remote = True

    def run(
        self, fn: Callable[..., Any], calls: Sequence[tuple], shared: tuple = ()
    ) -> Iterator[Any]:
        import ray

        from heave_gym._jit import package_stamp

        started = self._connect(ray)
        try:
            task = ray.remote(num_cpus=self.cpus, max_retries=RAY_RETRIES)(_ray_task)
            refs = [ray.put(value) for value in shared]
            stamp = package_stamp()
            pending = [task.remote(stamp, fn, *refs, *call) for call in calls]
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                result, stats = ray.get(ready[0])
                self.stats.append(stats)
                yield result
        finally:
            if started:
                ray.shutdown()

    def _connect(self, ray: Any) -> bool:
        """Join the cluster (or start a local one); True when this call started Ray."""
        if ray.is_initialized():
            return False
        import logging

        address = self.address or os.environ.get("RAY_ADDRESS")
        if address:
            check_address(address)
        # "local": a new Ray on this machine, never one that happens to run here already
        local = {} if address else {"num_cpus": self.num_cpus, "include_dashboard": False}
        ray.init(address=address or "local", logging_level=logging.WARNING,
                 configure_logging=True, **local)  # fmt: skip
        return True

    def summary(self) -> str:
        """One line: tasks, nodes, and the tasks that compiled the kernels per node."""
        nodes = sorted({s.node for s in self.stats})
        compiled = [s for s in self.stats if s.compiled]
        seconds = sorted(s.seconds for s in self.stats)
        median = seconds[len(seconds) // 2] if seconds else 0.0
        return (f"ray: {len(self.stats)} tasks on {len(nodes)} node(s), median {median:.2f} s "
                f"per task; {len(compiled)} task(s) compiled the kernels"
                + (f" ({', '.join(f'{s.compiled:.0f} s' for s in compiled)})" if compiled
                   else ""))  # fmt: skip


#: s: how long :func:`check_address` waits for a Ray head to answer
CONNECT_TIMEOUT = 10.0


def check_address(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """A ValueError naming ``address`` unless it is a Ray cluster's address that answers
    within ``timeout`` seconds: ``HOST:PORT`` (or ``ray://HOST:PORT``) where something
    accepts a connection, or ``auto`` (Ray's own look-up). Ray itself waits forever, with
    warnings only, for a head that is not there."""
    if address == "auto":
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{address!r} is not a Ray address HOST:PORT (e.g. 10.0.0.1:6379), "
                         "ray://HOST:PORT or auto")  # fmt: skip
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as exc:
        why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise ValueError(f"{address}: no Ray head answers there ({why})") from None


def _ray_task(stamp: str, fn: Callable[..., Any], *args: Any) -> tuple[Any, TaskStats]:
    """A Ray task: ``fn(*args)`` on one numba thread; the first task of a node with a cold
    kernel cache compiles them under :func:`compile_lock` while the others wait for it.
    ``stamp``: the driver's :func:`~heave_gym._jit.package_stamp`; a worker whose heave-gym
    differs (another version or an edited copy) refuses to run rather than give other numbers."""
    import numba
    import ray

    import heave_gym
    from heave_gym._jit import package_stamp, quiet_compile_notice

    if package_stamp() != stamp:
        raise RuntimeError(f"the heave-gym of this Ray worker ({Path(heave_gym.__file__).parent}"
                           f", node {ray.get_runtime_context().get_node_id()[:12]}) is not the "
                           "driver's: install the same heave-gym on every node")  # fmt: skip
    numba.set_num_threads(1)
    quiet_compile_notice()
    start = time.perf_counter()
    compiled = compile_once()
    result = fn(*args)
    node = ray.get_runtime_context().get_node_id()
    return result, TaskStats(node, os.getpid(), time.perf_counter() - start, compiled)


def compile_once(faults: bool = False) -> float:
    """:func:`warm_kernels` under :func:`compile_lock` unless the cache holds the kernels: of
    the processes of a machine that start at once, one compiles while the others wait and
    then load what it wrote. Returns the seconds this process spent compiling (0.0: none)."""
    from heave_gym._jit import kernels_cached

    def cached() -> bool:
        return kernels_cached() and (not faults or kernels_cached(hooks=True))

    if cached():
        return 0.0
    start = time.perf_counter()
    with compile_lock():
        if cached():
            return 0.0
        warm_kernels(faults)
        return time.perf_counter() - start


def warm_kernels(faults: bool = False) -> None:
    """Compile (or load from the cache) the closed-loop entry points environments call
    (:data:`heave_gym._jit.ENV_ENTRIES`): a short episode alone (the single env's step) and
    two in a batch (threaded); with ``faults``, each also with the fault hooks
    (:attr:`heave_gym.core.LoopParams.hooks`)."""
    from heave_gym.config import load_config
    from heave_gym.evaluation import Episode, evaluate

    config = load_config()
    duration = config.waves.ramp_time + 1.0
    # any fault compiles the hooks; this one within the scored second after the ramp-in
    fault = {"kind": "valve_null_bias", "target": "1", "magnitude": 0.05,
             "onset": config.waves.ramp_time + 0.5, "duration": 0.25}  # fmt: skip
    for n in (1, 2):
        for with_faults in (False, True)[: 1 + faults]:
            episodes = [Episode("moderate", seed, faults=(fault,) if with_faults else ())
                        for seed in range(n)]  # fmt: skip
            evaluate(config, episodes, duration=duration)


@contextlib.contextmanager
def compile_lock() -> Iterator[None]:
    """An exclusive lock held by one process of this machine at a time (a file in the
    temporary folder, keyed on the package's compiled source, released if its holder dies)."""
    from heave_gym._jit import package_stamp

    path = Path(tempfile.gettempdir()) / f"heave-gym-compile-{package_stamp()[:16]}.lock"
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def shipped(*paths: str | Path) -> dict[str, bytes]:
    """File name → bytes of ``paths``: files carried by value to a worker."""
    return {Path(p).name: Path(p).read_bytes() for p in paths}


def materialize(files: dict[str, bytes]) -> Path:
    """The folder holding ``files`` on this machine: a temporary folder named after their
    contents, written once (atomically) and reused by every task given the same files."""
    from heave_gym.io import write_atomic

    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    folder = Path(tempfile.gettempdir()) / f"heave-gym-shipped-{digest.hexdigest()[:16]}"
    for name, data in files.items():
        path = folder / name
        if not (path.exists() and path.read_bytes() == data):
            write_atomic(path, lambda tmp, d=data: Path(tmp).write_bytes(d))
    return folder
