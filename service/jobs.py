"""Background jobs behind a small interface (submit / get / counts / shutdown), so Ray (or
anything else that runs a picklable callable somewhere) can replace the process pool
without touching the routes.

``ProcessJobRunner`` runs each job in a worker process at a lower priority, so fine-tuning
does not take the serving process's CPU or GIL.  Every job's state is a record in the
store's ``jobs/`` folder, written by the server and by the worker (progress), so after a
crash or restart ``GET /adapt/{id}`` still says how the job ended: succeeded, failed, or
``interrupted`` (with the version it had stored, if any).
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
import re
import signal
import threading
import time
import uuid
from collections.abc import Callable
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Protocol

from contract.schemas import JOB_ID_PATTERN, JobStatus
from service.store import atomic_write_text

log = logging.getLogger("biadapt.service")

Progress = Callable[[float], None]
"""A job reports its progress as a fraction in [0, 1]."""
Work = Callable[[Progress], dict]
"""What a job does; it must pickle (a top-level callable object), as it runs in a worker."""
Finish = Callable[[dict], dict]
"""Runs in the serving process on the work's result (e.g. activates the new version)."""

UNFINISHED = ("queued", "running")
STATUSES = (*UNFINISHED, "succeeded", "failed", "interrupted")
_JOB_ID = re.compile(JOB_ID_PATTERN)


@dataclass(frozen=True)
class JobState:
    job_id: str
    status: JobStatus  # one of STATUSES
    progress: float = 0.0
    result: dict = field(default_factory=dict)  # what the job returned
    error: str | None = None
    labels: dict = field(default_factory=dict)  # what the submitter said the job is
    created: float = 0.0
    worker_pid: int | None = None


class JobRecords:
    """One JSON file per job, each replaced atomically: never half-written, and kept across
    restarts.  The last ``keep`` finished jobs are kept; unfinished ones always."""

    def __init__(self, directory: Path, keep: int = 200):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.keep = keep

    def _path(self, job_id: str) -> Path:
        if not _JOB_ID.fullmatch(job_id):
            raise ValueError(f"invalid job id {job_id!r}")
        return self.directory / f"{job_id}.json"

    def write(self, job: JobState) -> None:
        atomic_write_text(self._path(job.job_id), json.dumps(asdict(job)))

    def read(self, job_id: str) -> JobState | None:
        try:
            return JobState(**json.loads(self._path(job_id).read_text(encoding="utf-8")))
        except FileNotFoundError:
            return None
        except (OSError, ValueError, TypeError):
            log.warning("job record %s is unreadable; ignored", job_id)
            return None

    def all(self) -> list[JobState]:
        jobs = (self.read(p.stem) for p in self.directory.glob("*.json") if _JOB_ID.fullmatch(p.stem))
        return sorted((j for j in jobs if j is not None), key=lambda j: j.created)

    def prune(self) -> None:
        finished = [j for j in self.all() if j.status not in UNFINISHED]
        for old in finished[: max(0, len(finished) - self.keep)]:
            self._path(old.job_id).unlink(missing_ok=True)


def _watch_parent(parent_pid: int) -> None:
    """A worker must not outlive the server that would record its end."""
    while os.getppid() == parent_pid:
        time.sleep(0.5)
    os._exit(1)


def _start_worker(niceness: int, threads: int, parent_pid: int) -> None:
    os.nice(niceness)
    import torch

    torch.set_num_threads(threads)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True, name="parent-watch").start()


def _run_in_worker(records_dir: str, job_id: str, work: Work) -> dict:
    """In the worker process: mark the record running, report progress into it (at most a
    few times a second), and keep the result in it as soon as the work returns."""
    records = JobRecords(Path(records_dir))
    queued = records.read(job_id)
    if queued is None:
        raise RuntimeError(f"job {job_id} has no record to run from")
    job = replace(queued, status="running", worker_pid=os.getpid())
    records.write(job)
    last = 0.0

    def progress(fraction: float) -> None:
        nonlocal job, last
        job = replace(job, progress=min(1.0, max(0.0, float(fraction))))
        if time.monotonic() - last > 0.25:
            records.write(job)
            last = time.monotonic()

    result = work(progress)
    records.write(replace(job, result=result))
    return result


def _message(err: BaseException) -> str:
    """What a job's caller is told; the traceback goes to the log."""
    return getattr(err, "message", None) or str(err) or "the job failed (see the server log)"


class JobRunner(Protocol):
    def submit(self, work: Work, labels: dict, finish: Finish | None = None) -> JobState: ...

    def get(self, job_id: str) -> JobState | None: ...

    def counts(self) -> dict[str, int]: ...

    def shutdown(self) -> None: ...


class ProcessJobRunner:
    """Jobs in ``workers`` spawned worker processes (``os.nice(niceness)``, ``threads`` torch
    threads each), recorded in ``records``.  Opening it marks jobs that a previous server
    left unfinished as interrupted."""

    def __init__(self, records: JobRecords, workers: int = 1, niceness: int = 10, threads: int = 1):
        self.records = records
        self._workers, self._niceness, self._threads = workers, niceness, threads
        self._pool: ProcessPoolExecutor | None = None
        self._lock = threading.Lock()
        for job in records.all():
            if job.status in UNFINISHED:
                records.write(replace(job, status="interrupted", error="the server stopped before the job ended"))

    def _executor(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                self._pool = ProcessPoolExecutor(
                    self._workers,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=_start_worker,
                    initargs=(self._niceness, self._threads, os.getpid()),
                )
            return self._pool

    def submit(self, work: Work, labels: dict, finish: Finish | None = None) -> JobState:
        job = JobState(uuid.uuid4().hex, "queued", labels=dict(labels), created=time.time())
        self.records.write(job)
        self.records.prune()
        future = self._executor().submit(_run_in_worker, str(self.records.directory), job.job_id, work)
        future.add_done_callback(lambda f: self._done(job.job_id, finish, f))
        return job

    def _done(self, job_id: str, finish: Finish | None, future: Future) -> None:
        job = self.records.read(job_id) or JobState(job_id, "queued")
        try:
            result = future.result()
        except (BrokenProcessPool, CancelledError):
            log.warning("job %s interrupted: its worker process ended", job_id)
            with self._lock:
                self._pool = None  # a broken pool takes no more work; the next job gets a new one
            self.records.write(replace(job, status="interrupted", error="the worker process ended before the job did"))
            return
        except Exception as err:  # a failed job is recorded, never raised (logged with its traceback)
            log.warning("job %s failed: %s", job_id, err, exc_info=err)
            self.records.write(replace(job, status="failed", error=_message(err)))
            return
        try:
            result = finish(result) if finish is not None else result
        except Exception as err:
            log.warning("job %s: finishing failed: %s", job_id, err, exc_info=err)
            self.records.write(replace(job, status="failed", result=result, error=_message(err)))
            return
        self.records.write(replace(job, status="succeeded", progress=1.0, result=result))

    def get(self, job_id: str) -> JobState | None:
        return self.records.read(job_id)

    def counts(self) -> dict[str, int]:
        out = dict.fromkeys(STATUSES, 0)
        for job in self.records.all():
            out[job.status] += 1
        return out

    def shutdown(self) -> None:
        """Stop the workers; their jobs are recorded as interrupted."""
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is None:
            return
        pool.shutdown(wait=False, cancel_futures=True)
        for job in self.records.all():
            if job.status == "running" and job.worker_pid:
                try:
                    os.kill(job.worker_pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
            if job.status in UNFINISHED:
                self.records.write(replace(job, status="interrupted", error="the server stopped before the job ended"))
