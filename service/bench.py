"""``biadapt bench serve``: requests/s and latency of /propose and /map over loopback HTTP,
against the same calls made in-process, so the cost of HTTP + encoding is measured directly."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from client import BiAdaptClient, explicit_source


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
    return {"p50_ms": float(np.percentile(ms, 50)), "p95_ms": float(np.percentile(ms, 95)), "p99_ms": float(np.percentile(ms, 99)),
            "mean_ms": float(ms.mean())}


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

    target = synthetic_observation("syn-pliers", angle=0.7, size=cfg.image_size, n_points=max(2048, model.cfg.n_points), seed=cfg.seed)
    source_obs = synthetic_observation("syn-scissors", size=cfg.image_size, seed=cfg.seed + 1)
    kp = source_obs.meta["keypoints_px"]
    uv1, uv2 = kp["base_grip"], kp["moving_grip"]
    wire_source = explicit_source(source_obs.rgb, source_obs.depth, source_obs.intrinsics, source_obs.part_mask, uv1, uv2, "bench")
    source = Source("bench", source_obs.rgb, source_obs.depth, source_obs.intrinsics, source_obs.part_mask, np.asarray(uv1, int), np.asarray(uv2, int))
    points = target.points

    direct = {
        "propose": lambda: propose(model, points, cfg.task, n_samples=cfg.n_samples, top_k=cfg.top_k, seed=cfg.seed),
        "map": lambda: map_contacts(backbone, target.robot_view(), [source], task=cfg.task, k=1),
    }
    over_http = {
        "propose": lambda c: (lambda: c.propose(points, cfg.task, n_samples=cfg.n_samples, top_k=cfg.top_k, seed=cfg.seed)),
        "map": lambda c: (lambda: c.map_observation(target, cfg.task, k=1, sources=[wire_source])),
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
            entry = {
                "in_process": percentiles(d_times),
                "http_sequential": percentiles(h_times),
                "added_ms": (h - d) * 1e3,
                "added_fraction": (h - d) / d,
                "http_concurrent": concurrent(over_http[name], url, cfg.requests, cfg.concurrency),
            }
            report["endpoints"][name] = entry
            log(f"{name}: in-process p50 {d * 1e3:.1f} ms, HTTP p50 {h * 1e3:.1f} ms (+{entry['added_fraction']:.1%}), "
                f"{entry['http_concurrent']['rps']:.1f} req/s at concurrency {cfg.concurrency}")
    report["propose_overhead_within_10pct"] = report["endpoints"]["propose"]["added_fraction"] <= 0.10
    return report
