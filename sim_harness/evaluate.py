"""Evaluation: a fixed, seeded list of episodes per (task, split), run with a policy.

An episode is one reset (object, joint start, camera, all from the episode seed) and one
interaction.  Success rate counts every episode (an invalid trial is not a success) and
comes with the Wilson 95% interval; the share of valid trials is reported beside it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from biadapt.stats import rate_summary
from sim_harness.pool import Backend, make_pool

if TYPE_CHECKING:
    from sim_harness.recording import RecordConfig


@dataclass(frozen=True)
class Episode:
    index: int
    instance_id: str
    task: str
    seed: int


def plan_episodes(task: str, split: str, n: int, seed: int = 0, instances: list[str] | None = None) -> list[Episode]:
    """The episode list of ``split``'s instances (or of explicit instance ids)."""
    from sim_harness.assets.splits import instance_ids_for

    instances = list(instances or instance_ids_for(task, split))
    if not instances:
        raise ValueError(f"no instances for task {task!r} split {split!r}")
    return [Episode(i, instances[i % len(instances)], task, 10_000_019 * (seed + 1) + i) for i in range(n)]


@dataclass(frozen=True)
class PolicySpec:
    """Picklable description of a policy, built inside each worker."""

    name: str  # a scripted policy (SCRIPTED_POLICIES) | a learned policy served by a server
    server_url: str | None = None


SCRIPTED_POLICIES = ("heuristic", "oracle")  # read the simulator: no server, no checkpoint


def build_policy(spec: PolicySpec):
    if spec.name == "heuristic":
        from sim_harness.heuristic import HeuristicPolicy

        return HeuristicPolicy()
    if spec.name == "oracle":
        from sim_harness.oracle import OraclePolicy

        return OraclePolicy()
    from sim_harness.remote_policy import RemotePolicy

    return RemotePolicy(spec)


class _EvalWorker:
    def __init__(self, spec: PolicySpec, dual_check: bool, depth_noise: bool = False, record: "RecordConfig | None" = None):
        from sim_harness.depth_noise import DepthNoise
        from sim_harness.env import BimanualEnv, EnvConfig

        # Scripted policies read the simulator, not the camera: no picture to render.
        self.env = BimanualEnv(EnvConfig(dual_check=dual_check, depth_noise=DepthNoise() if depth_noise else None,
                                         render=spec.name not in SCRIPTED_POLICIES))
        self.policy = build_policy(spec)
        self.method, self.record = spec.name, record


def run_episode(env, policy, episode: Episode, record: "RecordConfig | None" = None, method: str = "policy") -> dict:
    """One episode: reset from its seed, one action pair from ``policy``, one interaction.
    The policy gets the robot's view of the observation (no ground truth); the heuristic and
    oracle policies read the simulator through ``env`` instead, as their names say (and an
    environment that does not render gives them no observation at all).  The row holds the
    actions, so ``biadapt replay`` can re-run it; with ``record`` (and an index it wants) the
    episode is also filmed to ``record.video_path(..., method)``."""
    from sim_harness.primitive import action_fields
    from sim_harness.recording import caption_of, record_step

    observation, _ = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": episode.task})
    view = observation.robot_view() if observation is not None else None
    pair = policy.act(env, view, episode)
    if record is not None and record.wants(episode.index):
        info, recorder = record_step(env, pair, caption_of(episode.task, episode.instance_id, episode.seed, method), record.film)
        recorder.save(record.video_path(episode.task, episode.instance_id, episode.seed, method))
    else:
        info = env.step(pair)[4]
    return {"index": episode.index, "instance_id": episode.instance_id, "task": episode.task, "seed": episode.seed, **info,
            **action_fields(pair)}


def _run_in_worker(worker: _EvalWorker, episode: Episode) -> dict:
    return run_episode(worker.env, worker.policy, episode, worker.record, worker.method)


def evaluate(spec: PolicySpec, task: str, split: str, n: int, workers: int = 1, seed: int = 0,
             progress: Callable[[int, int], None] | None = None, dual_check: bool = True,
             backend: Backend = Backend(), depth_noise: bool = False, instances: list[str] | None = None,
             record: "RecordConfig | None" = None) -> dict:
    """``record``: film the episodes it wants (``sim_harness.recording``) as they run."""
    episodes = plan_episodes(task, split, n, seed, instances)
    pool = make_pool(_WorkerFactory(spec, dual_check, depth_noise, record), _run_in_worker, workers, backend)
    results = []
    try:
        for result in pool.imap_unordered(episodes):
            results.append(result)
            if progress:
                progress(len(results), len(episodes))
    finally:
        pool.close()
    results.sort(key=lambda r: r["index"])
    return summarise(results) | {"policy": spec.name, "task": task, "split": split, "seed": seed, "dual_check": dual_check,
                                 "depth_noise": depth_noise,
                                 "results": results}


def summarise(results: list[dict]) -> dict:
    successes = sum(bool(r["success"]) for r in results)
    valid = sum(bool(r["valid"]) for r in results)
    reasons: dict[str, int] = {}
    for r in results:
        if r["invalid_reason"]:
            reasons[r["invalid_reason"]] = reasons.get(r["invalid_reason"], 0) + 1
    return rate_summary(successes, len(results)) | {"valid": valid, "invalid_reasons": reasons}


class _WorkerFactory:
    """Module-level callable (lambdas do not pickle into spawned workers)."""

    def __init__(self, spec: PolicySpec, dual_check: bool, depth_noise: bool = False, record: "RecordConfig | None" = None):
        self.spec, self.dual_check, self.depth_noise, self.record = spec, dual_check, depth_noise, record

    def __call__(self) -> _EvalWorker:
        return _EvalWorker(self.spec, self.dual_check, self.depth_noise, self.record)
