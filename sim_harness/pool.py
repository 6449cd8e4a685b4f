"""Where work runs: in this process, in a pool of long-lived worker processes, or on Ray.

Collection and evaluation only need ``imap_unordered(items)`` over a worker function whose
per-worker state (a SAPIEN scene, a warmed-up renderer) is built once by ``init``.  The
process pool is the default; ``Backend("ray")`` runs the same protocol on Ray actors (one
actor per worker, each holding its own state), on a local Ray or an existing cluster.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Protocol

BACKENDS = ("process", "ray")


@dataclass(frozen=True)
class Backend:
    """Which engine runs the workers. ``ray_address``: an existing cluster ("auto", or
    "ray://head:10001"); None starts a local Ray unless ``RAY_ADDRESS`` names one."""

    name: str = "process"
    ray_address: str | None = None

    def __post_init__(self):
        if self.name not in BACKENDS:
            raise ValueError(f"unknown backend {self.name!r}; expected one of {', '.join(BACKENDS)}")


_worker_state: Any = None
_worker_fn: Callable | None = None


class WorkerPool(Protocol):
    def imap_unordered(self, items: Iterable) -> Iterator: ...

    def close(self) -> None: ...  # when the work is done: the workers finish and leave

    def terminate(self) -> None: ...  # when it is interrupted: the workers stop now


class InlinePool:
    """Runs everything in the calling process (``workers=1``; also easiest to debug)."""

    def __init__(self, init: Callable[[], Any], fn: Callable[[Any, Any], Any]):
        self.state = init()
        self.fn = fn

    def imap_unordered(self, items: Iterable) -> Iterator:
        for item in items:
            yield self.fn(self.state, item)

    def close(self) -> None:
        self.state = None

    def terminate(self) -> None:
        self.close()


def _process_init(init: Callable[[], Any], fn: Callable) -> None:
    global _worker_state, _worker_fn
    _worker_state, _worker_fn = init(), fn


def _process_call(item):
    assert _worker_fn is not None  # set by _process_init in this worker
    return _worker_fn(_worker_state, item)


class ProcessPool:
    """``workers`` spawned processes, each with its own state from ``init``."""

    def __init__(self, init: Callable[[], Any], fn: Callable[[Any, Any], Any], workers: int):
        context = mp.get_context("spawn")  # SAPIEN and torch do not survive fork well
        self.pool = context.Pool(workers, initializer=_process_init, initargs=(init, fn))

    def imap_unordered(self, items: Iterable) -> Iterator:
        return self.pool.imap_unordered(_process_call, items)

    def close(self) -> None:
        self.pool.close()
        self.pool.join()

    def terminate(self) -> None:
        self.pool.terminate()
        self.pool.join()


class _RayWorker:
    """The body of one Ray actor: its state is built once, then ``fn`` runs per item."""

    def __init__(self, init: Callable[[], Any], fn: Callable[[Any, Any], Any]):
        self.state, self.fn = init(), fn

    def call(self, item):
        return self.fn(self.state, item)


def _init_ray(address: str | None) -> bool:
    """Start (or join) Ray unless this process already did; True if this call did."""
    try:
        import ray
    except ImportError:
        raise RuntimeError("--backend ray needs Ray: pip install 'bi-adapt[ray]'") from None

    if ray.is_initialized():
        return False
    ray.init(address=address, include_dashboard=False, log_to_driver=False)
    return True


@contextmanager
def engine_session(backend: Backend):
    """Keeps one Ray session open across several pools (e.g. one evaluation per task)."""
    started = backend.name == "ray" and _init_ray(backend.ray_address)
    try:
        yield
    finally:
        if started:
            import ray

            ray.shutdown()


class RayPool:
    """``workers`` Ray actors (one CPU each), each with its own state from ``init``.

    Connects to ``address`` (or ``RAY_ADDRESS``) when given, else starts a local Ray; a Ray
    that this process already initialised is reused and left running.
    """

    def __init__(
        self, init: Callable[[], Any], fn: Callable[[Any, Any], Any], workers: int, address: str | None = None
    ):
        self.started_ray = _init_ray(address)
        import ray
        from ray.util import ActorPool

        self.ray = ray
        actor = ray.remote(num_cpus=1)(_RayWorker)
        self.actors: list[Any] = [actor.remote(init, fn) for _ in range(workers)]  # Ray actor handles
        self.pool = ActorPool(self.actors)

    def imap_unordered(self, items: Iterable) -> Iterator:
        return self.pool.map_unordered(lambda worker, item: worker.call.remote(item), list(items))

    def close(self) -> None:
        for worker in self.actors:
            self.ray.kill(worker)
        self.actors = []
        if self.started_ray:
            self.ray.shutdown()

    def terminate(self) -> None:
        self.close()  # killing the actors is already immediate


def _make_pool(
    init: Callable[[], Any], fn: Callable[[Any, Any], Any], workers: int, backend: Backend = Backend()
) -> WorkerPool:
    if backend.name == "ray":
        return RayPool(init, fn, workers, backend.ray_address)
    return InlinePool(init, fn) if workers <= 1 else ProcessPool(init, fn, workers)


@contextmanager
def worker_pool(
    init: Callable[[], Any], fn: Callable[[Any, Any], Any], workers: int, backend: Backend = Backend()
) -> Iterator[WorkerPool]:
    """A pool of ``workers`` (1: in this process) for a ``with`` block; ``init`` and ``fn``
    must be module-level (picklable) callables.  It is closed when the block ends and
    terminated when an exception leaves it (Ctrl-C, or SIGTERM through the ``biadapt``
    command), so no worker outlives an interrupted run; the items in flight are lost, and a
    resumed run redoes them."""
    pool = _make_pool(init, fn, workers, backend)
    try:
        yield pool
    except BaseException:
        pool.terminate()
        raise
    pool.close()
