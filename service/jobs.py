"""Background jobs behind a small interface (submit / get / shutdown), so a process pool or
Ray can replace the thread pool without touching the routes."""

from __future__ import annotations

import logging
import threading
import uuid
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Protocol

log = logging.getLogger("biadapt.service")

Progress = Callable[[float], None]
"""A job reports its progress as a fraction in [0, 1]."""


@dataclass(frozen=True)
class JobState:
    job_id: str
    status: str  # queued | running | succeeded | failed
    progress: float = 0.0
    result: dict = field(default_factory=dict)  # what the job returned
    error: str | None = None
    labels: dict = field(default_factory=dict)  # what the submitter said the job is


class JobRunner(Protocol):
    def submit(self, work: Callable[[Progress], dict], labels: dict) -> JobState: ...

    def get(self, job_id: str) -> JobState | None: ...

    def counts(self) -> dict[str, int]: ...

    def shutdown(self) -> None: ...


class ThreadJobRunner:
    """Runs jobs on a few threads (torch releases the GIL, so inference keeps answering);
    remembers the last ``keep`` jobs."""

    def __init__(self, workers: int = 1, keep: int = 200):
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="biadapt-adapt")
        self._jobs: OrderedDict[str, JobState] = OrderedDict()
        self._lock = threading.Lock()
        self._keep = keep

    def _set(self, job_id: str, **changes) -> None:
        with self._lock:
            self._jobs[job_id] = replace(self._jobs[job_id], **changes)

    def submit(self, work: Callable[[Progress], dict], labels: dict) -> JobState:
        job = JobState(uuid.uuid4().hex, "queued", labels=dict(labels))
        with self._lock:
            self._jobs[job.job_id] = job
            finished = [j for j, s in self._jobs.items() if s.status in ("succeeded", "failed")]
            for old in finished[: max(0, len(self._jobs) - self._keep)]:
                del self._jobs[old]
        self._pool.submit(self._run, job.job_id, work)
        return job

    def _run(self, job_id: str, work: Callable[[Progress], dict]) -> None:
        self._set(job_id, status="running")
        try:
            result = work(lambda fraction: self._set(job_id, progress=min(1.0, max(0.0, float(fraction)))))
        except Exception as err:  # noqa: BLE001 - a failed job is reported, never raised into the pool
            message = getattr(err, "message", None) or f"{type(err).__name__}: {err}"
            log.warning("job %s failed: %s", job_id, message)
            self._set(job_id, status="failed", error=message)
        else:
            self._set(job_id, status="succeeded", progress=1.0, result=result)

    def get(self, job_id: str) -> JobState | None:
        with self._lock:
            return self._jobs.get(job_id)

    def counts(self) -> dict[str, int]:
        with self._lock:
            out = {s: 0 for s in ("queued", "running", "succeeded", "failed")}
            for job in self._jobs.values():
                out[job.status] += 1
            return out

    def shutdown(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
