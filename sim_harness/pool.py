"""Where work runs: in this process, or in a pool of long-lived worker processes.

Collection and evaluation only need ``imap_unordered(items)`` over a worker function whose
per-process state (a SAPIEN scene, a warmed-up renderer) is built once by ``init``.  A Ray
actor pool satisfies the same protocol, so scaling out means adding one class here.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol

_worker_state: Any = None
_worker_fn: Callable | None = None


class WorkerPool(Protocol):
    def imap_unordered(self, items: Iterable) -> Iterator: ...

    def close(self) -> None: ...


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


def _process_init(init: Callable[[], Any], fn: Callable) -> None:
    global _worker_state, _worker_fn
    _worker_state, _worker_fn = init(), fn


def _process_call(item):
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


def make_pool(init: Callable[[], Any], fn: Callable[[Any, Any], Any], workers: int) -> WorkerPool:
    """``init`` and ``fn`` must be module-level (picklable) callables."""
    return InlinePool(init, fn) if workers <= 1 else ProcessPool(init, fn, workers)
