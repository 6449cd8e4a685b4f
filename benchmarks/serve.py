"""``biadapt bench serve`` (registered by ``benchmarks.cli``): requests/s and latency of /propose and /map over loopback HTTP,
against the same calls made in-process, so the cost of HTTP + encoding is measured directly."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from client import BiAdaptClient, ProposeResult, explicit_source


@dataclass(frozen=True)
class BenchConfig:
    task: str = "unfolding"
    requests: int = 40  # per endpoint and mode
    concurrency: int = 4
    n_samples: int = 32
    top_k: int = 5
    image_size: int = 224
    seed: int = 0


def percentiles(seconds: list[float]) -> dict[str, float]:
    ms = np.asarray(seconds) * 1e3
    return {
        "p50_ms": float(np.percentile(ms, 50)),
        "p95_ms": float(np.percentile(ms, 95)),
        "p99_ms": float(np.percentile(ms, 99)),
        "mean_ms": float(ms.mean()),
    }


def timed(fn: Callable[[], object], n: int) -> list[float]:
    out = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def concurrent(make_call: Callable[[BiAdaptClient], Callable[[], object]], url: str, n: int, workers: int) -> dict:
    """``n`` calls spread over ``workers`` threads, each with its own client."""
    clients = [BiAdaptClient(url, retries=0) for _ in range(workers)]
    calls = [make_call(c) for c in clients]
    per_worker = [n // workers + (i < n % workers) for i in range(workers)]
    start = time.perf_counter()
    with ThreadPoolExecutor(workers) as pool:
        lat = [t for ts in pool.map(lambda i: timed(calls[i], per_worker[i]), range(workers)) for t in ts]
    wall = time.perf_counter() - start
    for c in clients:
        c.close()
    return {"requests": n, "concurrency": workers, "rps": n / wall, **percentiles(lat)}


def run(url: str, cfg: BenchConfig, model, backbone, log: Callable[[str], None] = print) -> dict:
    """Both endpoints, sequential (vs in-process) and concurrent; ``model`` and ``backbone``
    are the same ones the server uses, for the in-process baseline."""
    from models.correspondence import Source, map_contacts
    from models.correspondence.synthetic import synthetic_observation
    from models.inference import propose

    target = synthetic_observation(
        "syn-pliers", angle=0.7, size=cfg.image_size, n_points=max(2048, model.cfg.n_points), seed=cfg.seed
    )
    source_obs = synthetic_observation("syn-scissors", size=cfg.image_size, seed=cfg.seed + 1)
    assert source_obs.meta is not None and source_obs.part_mask is not None  # a synthetic frame has its ground truth
    kp = source_obs.meta["keypoints_px"]
    uv1, uv2 = kp["base_grip"], kp["moving_grip"]
    wire_source = explicit_source(
        source_obs.rgb, source_obs.depth, source_obs.intrinsics, source_obs.part_mask, uv1, uv2, "bench"
    )
    source = Source(
        "bench",
        source_obs.rgb,
        source_obs.depth,
        source_obs.intrinsics,
        source_obs.part_mask,
        np.asarray(uv1, int),
        np.asarray(uv2, int),
    )
    points = target.points

    direct = {
        "propose": lambda: propose(model, points, cfg.task, n_samples=cfg.n_samples, top_k=cfg.top_k, seed=cfg.seed),
        "map": lambda: map_contacts(backbone, target.robot_view(), [source], task=cfg.task, k=1),
    }
    over_http = {
        "propose": lambda c: (
            lambda: c.propose(points, cfg.task, n_samples=cfg.n_samples, top_k=cfg.top_k, seed=cfg.seed)
        ),
        "map": lambda c: lambda: c.map_observation(target, cfg.task, k=1, sources=[wire_source]),
    }
    report: dict = {"url": url, "config": cfg.__dict__, "endpoints": {}}
    with BiAdaptClient(url, retries=0) as client:
        for name in ("propose", "map"):
            http_call = over_http[name](client)
            http_call(), direct[name]()  # warm both paths
            # Interleave the two, so drift of the machine hits both alike.
            d_times, h_times = [], []
            for _ in range(cfg.requests):
                d_times += timed(direct[name], 1)
                h_times += timed(http_call, 1)
            d, h = statistics.median(d_times), statistics.median(h_times)
            entry: dict[str, Any] = {
                "in_process": percentiles(d_times),
                "http_sequential": percentiles(h_times),
                "added_ms": (h - d) * 1e3,
                "added_fraction": (h - d) / d,
                "http_concurrent": concurrent(over_http[name], url, cfg.requests, cfg.concurrency),
            }
            report["endpoints"][name] = entry
            log(
                f"{name}: in-process p50 {d * 1e3:.1f} ms, HTTP p50 {h * 1e3:.1f} ms (+{entry['added_fraction']:.1%}), "
                f"{entry['http_concurrent']['rps']:.1f} req/s at concurrency {cfg.concurrency}"
            )
    report["propose_overhead_within_10pct"] = report["endpoints"]["propose"]["added_fraction"] <= 0.10
    return report


def during_adapt(url: str, token: str, cfg: BenchConfig, adapt_steps: int, log: Callable[[str], None] = print) -> dict:
    """/propose latency with the server idle, then while a fine-tuning job runs (from its
    first step on), in one run (same client, same request); goal: p99 during adaptation
    <= 1.5x idle.  The job's version is not activated."""
    from client import InteractionRecord
    from models.correspondence.synthetic import synthetic_observation

    points = synthetic_observation("syn-pliers", angle=0.7, size=cfg.image_size, n_points=4096, seed=cfg.seed).points
    with BiAdaptClient(url, token=token, retries=0, timeout=120) as client:

        def call() -> ProposeResult:
            return client.propose(points, cfg.task, n_samples=cfg.n_samples, top_k=cfg.top_k, seed=cfg.seed)

        seeds = call().actions
        idle = timed(call, cfg.requests)
        trials = [InteractionRecord(points, a.p1, a.R1, a.p2, a.R2, i % 2 == 0) for i, a in enumerate(seeds)]
        job = client.adapt(
            "bench", cfg.task, trials, steps=adapt_steps, activate=False, name=f"bench-adapt-{time.time_ns()}"
        )
        deadline = time.monotonic() + 300
        while (first := client.adapt_status(job.job_id)).status in ("queued", "running") and first.progress == 0:
            if time.monotonic() > deadline:  # the worker got no CPU to take its first step
                raise RuntimeError("the fine-tuning job took no step within 300 s")
            time.sleep(0.2)
        during: list[float] = []
        start = time.monotonic()
        while len(during) < cfg.requests and client.adapt_status(job.job_id).status == "running":
            during += timed(call, 1)
        window = time.monotonic() - start
        status = client.adapt_status(job.job_id)
    if len(during) < max(5, cfg.requests // 2):
        raise RuntimeError(f"the job ended ({status.status}) after {len(during)} requests; raise --adapt-steps")
    report: dict[str, Any] = {
        "idle": {"requests": len(idle), **percentiles(idle)},
        "during_adapt": {"requests": len(during), **percentiles(during)},
        "adapt_job": {
            "job_id": job.job_id,
            "steps": adapt_steps,
            "status_after": status.status,
            "steps_during_window": round((status.progress - first.progress) / 0.95 * adapt_steps),
            "window_s": window,
        },
    }
    report["p99_ratio"] = report["during_adapt"]["p99_ms"] / report["idle"]["p99_ms"]
    report["p99_within_1_5x"] = report["p99_ratio"] <= 1.5
    log(
        f"propose idle p50/p95/p99 {report['idle']['p50_ms']:.1f}/{report['idle']['p95_ms']:.1f}/{report['idle']['p99_ms']:.1f} ms; "
        f"during adapt {report['during_adapt']['p50_ms']:.1f}/{report['during_adapt']['p95_ms']:.1f}/{report['during_adapt']['p99_ms']:.1f} ms "
        f"(p99 x{report['p99_ratio']:.2f})"
    )
    return report
