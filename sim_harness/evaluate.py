"""Evaluation: a fixed, seeded list of episodes per (task, split), run with a policy.

An episode is one reset (object, joint start, camera, all from the episode seed) and one
interaction.  Success rate counts every episode (an invalid trial is not a success) and
comes with the Wilson 95% interval; the share of valid trials is reported beside it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from biadapt.configuration import EvaluationSettings
from biadapt.stats import rate_summary
from sim_harness.methods import HEURISTIC, METHODS, ORACLE, RANDOM_PAIR, SCRIPTED_POLICIES
from sim_harness.pool import Backend, worker_pool

if TYPE_CHECKING:
    from sim_harness.env import EnvConfig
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
    version: str | None = None  # the checkpoint that answers a learned policy (None: the task's active one)
    feasible_only: bool = False  # a learned policy executes the best-ranked pair that passes client.feasibility


def build_policy(spec: PolicySpec):
    if spec.name == HEURISTIC.name:
        from sim_harness.heuristic import HeuristicPolicy

        return HeuristicPolicy()
    if spec.name == ORACLE.name:
        from sim_harness.oracle import OraclePolicy

        return OraclePolicy()
    if spec.name == RANDOM_PAIR.name:
        from sim_harness.random_pair import RandomPairPolicy

        return RandomPairPolicy()
    from sim_harness.remote_policy import RemotePolicy

    return RemotePolicy(spec)


class EvalWorker:
    """Per-worker state of evaluation: one environment, and each policy it was asked for,
    built on first use (the pipeline's cells share a worker across policies and versions);
    with ``record``, the episodes it wants are filmed (``sim_harness.recording``); with
    ``reuse_observations``, a start state met again is not rendered again
    (``sim_harness.observation_cache``)."""

    def __init__(
        self,
        env: EnvConfig,
        record: RecordConfig | None = None,
        reuse_observations: bool = EvaluationSettings.reuse_observations,
    ):
        from sim_harness.env import BimanualEnv
        from sim_harness.observation_cache import ObservationCache

        self.env = BimanualEnv(env, ObservationCache() if reuse_observations else None)
        self.record = record
        self.policies: dict[PolicySpec, object] = {}

    def run(self, spec: PolicySpec, episode: Episode, folder: str | None = None) -> dict:
        """``folder``: a subfolder of the recording's for this episode's video (the pipeline's cell)."""
        if spec not in self.policies:
            self.policies[spec] = build_policy(spec)
        record = self.record
        if record is not None and folder is not None:
            record = dataclasses.replace(record, out_dir=f"{record.out_dir}/{folder}")
        return run_episode(self.env, self.policies[spec], episode, record, spec.name)


class EvalWorkerInit:
    """Module-level callable (lambdas do not pickle into spawned workers)."""

    def __init__(
        self,
        env: EnvConfig,
        record: RecordConfig | None = None,
        reuse_observations: bool = EvaluationSettings.reuse_observations,
    ):
        self.env, self.record, self.reuse_observations = env, record, reuse_observations

    def __call__(self) -> EvalWorker:
        return EvalWorker(self.env, self.record, self.reuse_observations)


def run_item(worker: EvalWorker, item: tuple[object, PolicySpec, Episode, str | None]) -> tuple[object, dict]:
    """A pool's work item ``(tag, spec, episode, folder)``: the tag comes back with the
    episode's row; ``folder`` is where its video goes inside the recording's (if filmed)."""
    tag, spec, episode, folder = item
    return tag, worker.run(spec, episode, folder)


def run_items(
    worker: EvalWorker, items: list[tuple[object, PolicySpec, Episode, str | None]]
) -> list[tuple[object, dict]]:
    """Several ``run_item`` items back to back in one worker: the pipeline sends all of a
    start state's episodes together, so its observation is rendered once."""
    return [run_item(worker, item) for item in items]


def run_episode(env, policy, episode: Episode, record: RecordConfig | None = None, method: str = "policy") -> dict:
    """One episode: reset from its seed, one action pair from ``policy``, one interaction.
    The policy gets the robot's view of the observation (no ground truth); the heuristic and
    oracle policies read the simulator through ``env`` instead, as their names say (and an
    environment that does not render gives them no observation at all).  The row holds the
    actions (and what a policy says of its ``choice``), so ``biadapt replay`` can re-run it; with
    ``record`` (and an index it wants) the episode is also filmed to ``record.video_path(..., method)``."""
    from sim_harness.primitive import action_fields
    from sim_harness.recording import caption_of, record_step

    observation, _ = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": episode.task})
    view = observation.robot_view() if observation is not None else None
    pair = policy.act(env, view, episode)
    if record is not None and record.wants(episode.index):
        info, recorder = record_step(
            env, pair, caption_of(episode.task, episode.instance_id, episode.seed, method), record.film
        )
        recorder.save(record.video_path(episode.task, episode.instance_id, episode.seed, method))
    else:
        info = env.step(pair)[4]
    return {
        "index": episode.index,
        "instance_id": episode.instance_id,
        "task": episode.task,
        "seed": episode.seed,
        **info,
        **action_fields(pair),
        **getattr(policy, "choice", {}),
    }


def evaluate(
    spec: PolicySpec,
    task: str,
    split: str,
    n: int,
    workers: int = 1,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    env: EnvConfig | None = None,
    backend: Backend = Backend(),
    instances: list[str] | None = None,
    record: RecordConfig | None = None,
) -> dict:
    """``spec`` on the split's seeded episode list, in ``env`` (default ``EnvConfig()``;
    scripted policies other than random-pair read the simulator, not the camera, so their
    environment renders nothing);
    ``record``: film the episodes it wants (``sim_harness.recording``) as they run."""
    from sim_harness.env import EnvConfig, env_switches

    env = env or EnvConfig()
    if spec.name in SCRIPTED_POLICIES and not METHODS[spec.name].observes:
        env = dataclasses.replace(env, render=False)
    episodes = plan_episodes(task, split, n, seed, instances)
    results = []
    with worker_pool(EvalWorkerInit(env, record), run_item, workers, backend) as pool:
        for _, result in pool.imap_unordered([(None, spec, e, None) for e in episodes]):
            results.append(result)
            if progress:
                progress(len(results), len(episodes))
    results.sort(key=lambda r: r["index"])
    return summarise(results) | {
        "policy": spec.name,
        "task": task,
        "split": split,
        "seed": seed,
        **env_switches(env),
        "results": results,
    }


def summarise(results: list[dict]) -> dict:
    successes = sum(bool(r["success"]) for r in results)
    valid = sum(bool(r["valid"]) for r in results)
    reasons: dict[str, int] = {}
    for r in results:
        if r["invalid_reason"]:
            reasons[r["invalid_reason"]] = reasons.get(r["invalid_reason"], 0) + 1
    return rate_summary(successes, len(results)) | {"valid": valid, "invalid_reasons": reasons}
