"""Dynamic batching of concurrent /propose requests (as Triton's dynamic batcher does).

A request's own thread validates it, subsamples its cloud with its own seed and, after the
backbone, samples and ranks its actions with that same generator; only the backbone pass,
which draws nothing at random, is shared.  The first request for a model opens a batch and
waits up to ``window`` seconds (less once ``max_batch`` requests have joined), then runs
the backbone once on every joined cloud and hands each request its own rows.

Answers are bit-identical to unbatched ones when torch runs on one thread (the service's
tests check this).  With more threads torch splits the backbone's reductions according to
the batch size, and features differ from a lone pass by float rounding (measured: at most
4e-5); docs/architecture.md, "Dynamic batching".
"""

from __future__ import annotations

import threading
from collections import Counter
from typing import Any

from service import modelapi


class _Batch:
    def __init__(self) -> None:
        self.clouds: list[Any] = []
        self.full = threading.Event()
        self.done = threading.Event()
        self.features: list[Any] = []
        self.error: Exception | None = None


class FeatureBatcher:
    """``features_for(model)`` is a ``point_features`` for ``models.inference.propose`` that
    joins concurrent calls on the same model (the same loaded version) into one pass."""

    def __init__(self, window_s: float, max_batch: int):
        self.window_s, self.max_batch = window_s, max_batch
        self._lock = threading.Lock()
        self._open: dict[int, _Batch] = {}  # id(model) -> the batch still taking clouds
        self.batch_sizes: Counter[int] = Counter()  # how many backbone passes served how many requests

    def features_for(self, model: Any):
        return lambda cloud: self._features(model, cloud)

    def _features(self, model: Any, cloud: Any) -> Any:
        with self._lock:
            batch = self._open.get(id(model))
            leader = batch is None
            if batch is None:
                batch = self._open[id(model)] = _Batch()
            index = len(batch.clouds)
            batch.clouds.append(cloud)
            if len(batch.clouds) >= self.max_batch:
                del self._open[id(model)]
                batch.full.set()
        if not leader:
            batch.done.wait()
        else:
            batch.full.wait(self.window_s)
            with self._lock:
                if self._open.get(id(model)) is batch:
                    del self._open[id(model)]
                self.batch_sizes[len(batch.clouds)] += 1
            try:
                batch.features = modelapi.resolve("point_features_of_many")(model, batch.clouds)
            except Exception as err:  # noqa: BLE001 (re-raised below) every request of the batch sees the failure, not only the leader
                batch.error = err
            finally:
                batch.done.set()
        if batch.error is not None:
            raise batch.error
        return batch.features[index]
