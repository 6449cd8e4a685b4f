"""``BiAdaptClient`` (blocking) and ``AsyncBiAdaptClient`` (asyncio), on httpx.

Both expose the same methods, built in :class:`_Api` from the request builders in
``client._calls``; the async client's methods return awaitables.  Idempotent calls are
resent with exponential backoff after a transport failure or a 502/503/504; any call is
resent when the connection could not even be opened (the server never saw it).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Sequence
from typing import Any, cast

import httpx
import numpy as np

from biadapt.configuration import FinetuneRecipe
from client import _calls
from client._calls import Call, T
from client.errors import BiAdaptError, TransportError, error_for_status
from client.results import CandidatePair, InteractionRecord, MapResult, ProposeResult
from contract import schemas

RETRY_STATUSES = frozenset({502, 503, 504})
FINISHED = ("succeeded", "failed", "interrupted")


def _finished(job: schemas.AdaptJobOut) -> schemas.AdaptJobOut:
    """A finished job, or the error saying why it produced no usable result."""
    if job.status != "succeeded":
        raise BiAdaptError(f"adapt job {job.job_id} {job.status}: {job.error}")
    return job


class _StallClock:
    """How long a job has gone without news (its status or progress unchanged), counting only
    time this process ran: a gap between two polls far longer than the poll means this process
    was stopped or the machine slept, and the job's server with it, not that the job stalled."""

    def __init__(self, timeout: float, poll: float):
        self.timeout, self.longest_gap = timeout, max(10 * poll, 2.0)
        self.stalled, self.last, self.seen = 0.0, time.monotonic(), ("", -1.0)

    def check(self, job: schemas.AdaptJobOut) -> None:
        """Raise TimeoutError once the job has gone ``timeout`` seconds without news."""
        now = time.monotonic()
        if (job.status, job.progress) != self.seen:
            self.seen, self.stalled = (job.status, job.progress), 0.0
        else:
            self.stalled += min(now - self.last, self.longest_gap)
        self.last = now
        if self.stalled > self.timeout:
            raise TimeoutError(
                f"adapt job {job.job_id} still {job.status} at {job.progress:.0%}: no progress for {self.timeout:g} s"
            )


def _raise_for(response: httpx.Response) -> None:
    if response.status_code < 400:
        return
    message, field = response.text or response.reason_phrase, None
    try:
        body = schemas.ErrorBody.model_validate_json(response.content)
        message, field = body.error, body.field
    except ValueError:
        pass
    raise error_for_status(response.status_code, message, field)


def _should_retry(call: Call, attempt: int, attempts: int, error: Exception | None, status: int | None) -> bool:
    if attempt + 1 >= attempts:
        return False
    if isinstance(error, httpx.ConnectError):
        return True
    return call.idempotent and (error is not None or status in RETRY_STATUSES)


class _Api:
    """The API surface, shared by both clients; ``_send`` is the only transport-specific part."""

    def __init__(self, base_url: str, token: str | None, timeout: float, retries: int, backoff: float):
        if retries < 0 or backoff < 0 or timeout <= 0:
            raise ValueError("timeout must be > 0, retries and backoff >= 0")
        self.base_url = base_url.rstrip("/")
        self.retries = retries
        self.backoff = backoff
        self._headers = {"Authorization": f"Bearer {token}"} if token else {}
        self._timeout = httpx.Timeout(timeout)

    def _send(self, call: Call[T]) -> Any:
        raise NotImplementedError

    def _delay(self, attempt: int) -> float:
        return self.backoff * (2**attempt)

    # -- operations
    def healthz(self) -> dict:
        return self._send(_calls.healthz())

    def readyz(self) -> dict:
        return self._send(_calls.readyz())

    def metrics(self) -> str:
        """Prometheus text exposition."""
        return self._send(_calls.metrics())

    # -- inference
    def map(
        self,
        task: str,
        rgb: np.ndarray,
        depth: np.ndarray,
        intrinsics: np.ndarray,
        cam_to_world: np.ndarray,
        mask: np.ndarray | None = None,
        points: np.ndarray | None = None,
        k: int = 5,
        sources: Sequence[schemas.ExplicitSource] | None = None,
        seed: int = 0,
        perturbations: int = 0,
        version: str | None = None,
    ) -> MapResult:
        """Candidate contact pairs on the target image, from the supporting set (or ``sources``,
        made with :func:`client.explicit_source`): up to ``k`` distinct mapped pairs, each
        followed by ``perturbations`` local variants.  Pass ``points`` to have the pairs
        snapped to your own cloud; otherwise the server back-projects the depth inside the mask.
        ``version``: map with the sources that version added (default: the task's active one)."""
        return self._send(
            _calls.map_contacts(
                task, rgb, depth, intrinsics, cam_to_world, mask, points, k, sources, seed, perturbations, version
            )
        )

    def map_observation(
        self,
        observation: Any,
        task: str,
        k: int = 5,
        sources: Sequence[schemas.ExplicitSource] | None = None,
        seed: int = 0,
        perturbations: int = 0,
        version: str | None = None,
    ) -> MapResult:
        """:meth:`map` on a ``biadapt.observation.Observation``: its images, object mask and
        points (never its ground truth: part labels and meta stay on this side)."""
        o = observation
        return self.map(
            task,
            o.rgb,
            o.depth,
            o.intrinsics,
            o.cam_to_world,
            o.mask,
            o.points,
            k,
            sources,
            seed,
            perturbations,
            version,
        )

    def propose(
        self,
        points: np.ndarray,
        task: str,
        candidates: np.ndarray | Sequence[CandidatePair] | None = None,
        n_samples: int = 32,
        top_k: int = 5,
        seed: int = 0,
        orientations: int = 1,
        version: str | None = None,
    ) -> ProposeResult:
        """Ranked bimanual actions on a world-frame cloud (N, 3), best first; ``orientations``
        best orientations per contact (each its own action) instead of one.  ``version``: the
        checkpoint that answers (default: the task's active one), without activating it."""
        return self._send(_calls.propose(points, task, candidates, n_samples, top_k, seed, orientations, version))

    # -- adaptation
    def adapt(
        self,
        category: str,
        task: str,
        interactions: Sequence[InteractionRecord],
        steps: int = FinetuneRecipe.steps,
        lr: float = FinetuneRecipe.lr,
        seed: int = 0,
        name: str | None = None,
        activate: bool = True,
        recipe: dict | None = None,
        validation: Sequence[InteractionRecord] | None = None,
        sources: Sequence[schemas.ExplicitSource] | None = None,
        base: str | None = None,
    ) -> schemas.AdaptJobOut:
        """Start fine-tuning ``base`` (default: the task's active version) on these trials; returns the queued job.
        ``recipe`` sets the other fine-tuning options of /adapt (regulariser, reg_weight,
        invalid_negatives, push_weight); the critics' AUC on ``validation`` trials, before
        and after, is written into the result's meta with that on the trials themselves.
        ``sources`` (``explicit_source(**observed_source(obs, p1, p2))`` of successful
        trials) join the task's supporting set in the new version, for as long as it is active."""
        return self._send(
            _calls.adapt(
                category, task, interactions, steps, lr, seed, name, activate, recipe, validation, sources, base
            )
        )

    def adapt_status(self, job_id: str) -> schemas.AdaptJobOut:
        return self._send(_calls.adapt_status(job_id))

    # -- checkpoints
    def checkpoints(self) -> schemas.CheckpointList:
        return self._send(_calls.checkpoints())

    def checkpoint(self, name: str) -> schemas.CheckpointOut:
        return self._send(_calls.checkpoint(name))

    def activate(self, name: str) -> schemas.CheckpointList:
        """Make ``name`` the active version (also the way to roll back)."""
        return self._send(_calls.activate(name))

    def save_checkpoint(self, name: str, task: str, note: str | None = None) -> schemas.CheckpointOut:
        """Store the task's active model again under a new name (a snapshot to return to)."""
        return self._send(_calls.save(name, task, note))

    def export_checkpoint(self, name: str) -> bytes:
        """A bundle (tar of model.safetensors + meta.json) to keep or import elsewhere."""
        return self._send(_calls.export_bundle(name))

    def import_checkpoint(self, bundle: bytes, name: str) -> schemas.CheckpointOut:
        return self._send(_calls.import_bundle(bundle, name))

    def delete_checkpoint(self, name: str) -> schemas.CheckpointList:
        return self._send(_calls.delete(name))


class BiAdaptClient(_Api):
    """Blocking client.  Use as a context manager, or call :meth:`close`."""

    def __init__(
        self,
        base_url: str,
        token: str | None = None,
        timeout: float = 30.0,
        retries: int = 2,
        backoff: float = 0.1,
        transport: httpx.BaseTransport | None = None,
    ):
        super().__init__(base_url, token, timeout, retries, backoff)
        self._http = httpx.Client(
            base_url=self.base_url, headers=self._headers, timeout=self._timeout, transport=transport
        )

    def _send(self, call: Call[T]) -> T:
        attempts = 1 + self.retries
        for attempt in range(attempts):
            try:
                response = self._http.request(
                    call.method, call.path, json=call.json, content=call.content, params=call.params
                )
            except httpx.TransportError as err:
                if _should_retry(call, attempt, attempts, err, None):
                    time.sleep(self._delay(attempt))
                    continue
                raise TransportError(f"{call.method} {call.path}: {err!r}") from err
            if _should_retry(call, attempt, attempts, None, response.status_code):
                time.sleep(self._delay(attempt))
                continue
            _raise_for(response)
            return call.parse(response)
        raise AssertionError("unreachable")

    def wait_adapt(self, job_id: str, timeout: float = 600.0, poll: float = 0.2) -> schemas.AdaptJobOut:
        """Poll until the job ends; raises if it failed or was interrupted, and TimeoutError once
        it has gone ``timeout`` seconds without progress (a long job that progresses is waited
        for; time this process was stopped or asleep does not count)."""
        clock = _StallClock(timeout, poll)
        while (job := self.adapt_status(job_id)).status not in FINISHED:
            clock.check(job)
            time.sleep(poll)
        return _finished(job)

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> BiAdaptClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class AsyncBiAdaptClient(_Api):
    """asyncio client: the same methods as :class:`BiAdaptClient`, each to be awaited."""

    def __init__(
        self,
        base_url: str,
        token: str | None = None,
        timeout: float = 30.0,
        retries: int = 2,
        backoff: float = 0.1,
        transport: httpx.AsyncBaseTransport | None = None,
    ):
        super().__init__(base_url, token, timeout, retries, backoff)
        self._http = httpx.AsyncClient(
            base_url=self.base_url, headers=self._headers, timeout=self._timeout, transport=transport
        )

    async def _send(self, call: Call[T]) -> T:
        attempts = 1 + self.retries
        for attempt in range(attempts):
            try:
                response = await self._http.request(
                    call.method, call.path, json=call.json, content=call.content, params=call.params
                )
            except httpx.TransportError as err:
                if _should_retry(call, attempt, attempts, err, None):
                    await asyncio.sleep(self._delay(attempt))
                    continue
                raise TransportError(f"{call.method} {call.path}: {err!r}") from err
            if _should_retry(call, attempt, attempts, None, response.status_code):
                await asyncio.sleep(self._delay(attempt))
                continue
            _raise_for(response)
            return call.parse(response)
        raise AssertionError("unreachable")

    async def wait_adapt(self, job_id: str, timeout: float = 600.0, poll: float = 0.2) -> schemas.AdaptJobOut:
        clock = _StallClock(timeout, poll)
        # The shared methods are typed as the sync client's; here each returns an awaitable.
        while (job := await cast(Awaitable[schemas.AdaptJobOut], self.adapt_status(job_id))).status not in FINISHED:
            clock.check(job)
            await asyncio.sleep(poll)
        return _finished(job)

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> AsyncBiAdaptClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()
