"""Speed and memory of inference and training, measured on synthetic inputs (the figures
depend on the network's shapes, not on what the weights have learned)."""

from __future__ import annotations

import resource
import time

import numpy as np
import torch

from models.data import InteractionSet
from models.device import autocast, check_amp
from models.inference import propose
from models.networks import PerceptionConfig, PerceptionModel
from models.training import TrainConfig, epoch_batches, m2_step


def _random_cloud(rng: np.random.Generator, n: int) -> np.ndarray:
    """Points on a 0.2 m box surface: object-like density for the ball queries."""
    p = rng.uniform(-0.1, 0.1, (n, 3))
    axis = rng.integers(0, 3, n)
    p[np.arange(n), axis] = np.sign(p[np.arange(n), axis]) * 0.1
    return (p + [0, 0, 0.1]).astype(np.float32)


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def bench_propose(
    model: PerceptionModel, n_points: int, n_candidates: int, n_samples: int, repeats: int, seed: int = 0
) -> dict:
    """Latency of one batched ``propose`` call, and throughput (scored actions per second)
    batched vs. one candidate per call."""
    rng = np.random.default_rng(seed)
    cloud = _random_cloud(rng, n_points)
    cands = cloud[rng.integers(0, n_points, (n_candidates, 2))]
    task = model.task
    propose(model, cloud, task, cands, n_samples=n_samples, seed=0)  # warm-up
    times = []
    for r in range(repeats):
        t = time.perf_counter()
        propose(model, cloud, task, cands, n_samples=n_samples, top_k=5, seed=r)
        times.append(time.perf_counter() - t)
    t = time.perf_counter()
    for k in range(n_candidates):
        propose(model, cloud, task, cands[k : k + 1], n_samples=n_samples, top_k=1, seed=k)
    unbatched = time.perf_counter() - t
    actions = 2 * n_candidates * n_samples
    p50 = float(np.percentile(times, 50))
    return {
        "p50_ms": 1000 * p50,
        "p95_ms": 1000 * float(np.percentile(times, 95)),
        "peak_rss_mb": peak_rss_mb(),
        "n_points": n_points,
        "n_candidates": n_candidates,
        "n_samples": n_samples,
        "network_points": model.cfg.n_points,
        "threads": torch.get_num_threads(),
        "repeats": repeats,
        "batched_actions_per_s": actions / p50,
        "unbatched_actions_per_s": actions / unbatched,
    }


def bench_train(
    cfg: PerceptionConfig,
    train_cfg: TrainConfig,
    n_obs: int,
    trials_per_obs: int,
    steps: int,
    seed: int = 0,
    device: torch.device | str = "cpu",
    amp: bool = False,
) -> dict:
    """Phase-1 training throughput (the costly phase: backbone forward and backward), on
    ``device`` with bf16 autocast if ``amp``."""
    device = torch.device(device)
    check_amp(device, amp)
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    n = n_obs * trials_per_obs
    clouds = torch.from_numpy(np.stack([_random_cloud(rng, 8192) for _ in range(n_obs)]))
    obs_index = torch.arange(n_obs).repeat_interleave(trials_per_obs)

    def pick() -> torch.Tensor:
        return clouds[obs_index, torch.from_numpy(rng.integers(0, 8192, n))]

    rots = torch.linalg.qr(torch.randn(n, 3, 3))[0]
    rots = rots * torch.linalg.det(rots)[:, None, None]
    data = InteractionSet(
        cfg.task,
        clouds,
        obs_index,
        pick(),
        rots,
        pick(),
        rots.flip(0),
        torch.from_numpy((rng.random(n) < 0.5).astype(np.float32)),
        ["x"] * n,
        "bench",
    )
    model = PerceptionModel(cfg).to(device).train()
    opt = torch.optim.Adam(model.parameters(), lr=train_cfg.lr)
    gen = torch.Generator().manual_seed(seed)
    batches = epoch_batches(data, train_cfg, rng, balanced=True)
    seen, t = 0, time.perf_counter()
    for i in range(steps):
        trials = batches[i % len(batches)]
        with autocast(device, amp):
            loss, _ = m2_step(model, data, trials, gen)
        opt.zero_grad()
        loss.backward()
        opt.step()
        seen += len(trials)
    if device.type == "cuda":
        torch.cuda.synchronize()  # the steps were queued, not finished
    elapsed = time.perf_counter() - t
    return {
        "train_samples_per_s": seen / elapsed,
        "obs_per_s": steps * train_cfg.batch_obs / elapsed,
        "steps": steps,
        "batch_obs": train_cfg.batch_obs,
        "trials_per_obs": min(trials_per_obs, train_cfg.max_trials_per_obs),
        "device": str(device),
        "amp": amp,
        "threads": torch.get_num_threads(),
        "peak_rss_mb": peak_rss_mb(),
    }
