"""Prometheus metrics, in a registry per app (several apps can live in one process)."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "biadapt_requests", "HTTP requests", ["route", "method", "status"], registry=self.registry
        )
        self.latency = Histogram(
            "biadapt_request_seconds",
            "time to answer",
            ["route"],
            registry=self.registry,
            buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30),
        )
        self.jobs = Gauge(
            "biadapt_adapt_jobs", "adaptation jobs remembered, by status", ["status"], registry=self.registry
        )
        self.active = Gauge(
            "biadapt_active_version",
            "1 for each task's active checkpoint version",
            ["task", "version"],
            registry=self.registry,
        )
