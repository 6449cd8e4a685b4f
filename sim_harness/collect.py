"""Offline data collection: random two-gripper interactions on training objects.

Work is split into *states*: one object at one sampled joint value and camera, rendered
once, then ``interactions_per_state`` random interactions from the same physics snapshot.
States are numbered; state ``u`` always gets the same instance and seeds, so a resumed or
appended run continues the same sequence.  Workers are long-lived processes
or Ray actors (``sim_harness.pool``), each keeping its scene and warmed-up renderer.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from biadapt.configuration import CollectSettings
from biadapt.tasks import get_task, pull_direction_world
from sim_harness.assets.instances import file_safe
from sim_harness.dataset import DatasetWriter
from sim_harness.env import BimanualEnv, EnvConfig, env_switches, robot_env_config
from sim_harness.pool import Backend, worker_pool
from sim_harness.primitive import action_fields
from sim_harness.sampling import SamplingConfig, sample_interaction

if TYPE_CHECKING:
    from sim_harness.recording import RecordConfig


@dataclass(frozen=True)
class CollectConfig:
    task: str
    split: str = "train"
    n_interactions: int = CollectSettings.n_interactions
    interactions_per_state: int = CollectSettings.interactions_per_state
    workers: int = CollectSettings.workers
    seed: int = 0
    # The environment the interactions run in: one its switches describe (robot_env_config),
    # because dataset.json records it by them.
    env: EnvConfig = field(default_factory=EnvConfig)
    sampling: SamplingConfig = SamplingConfig()
    instances: tuple[str, ...] = ()  # explicit instance ids instead of the split's

    def __post_init__(self) -> None:
        if self.env != robot_env_config(**env_switches(self.env)):
            raise ValueError(
                "a collection's environment must be one of robot_env_config's (dual_check, depth_noise): "
                "dataset.json records it by those two switches"
            )


@dataclass(frozen=True)
class StateJob:
    unit: int
    instance_id: str
    task: str
    state_seed: int
    n: int
    sampling: SamplingConfig
    record: RecordConfig | None = None  # films interaction u * n + k when it wants that number


def plan_states(config: CollectConfig) -> list[StateJob]:
    from sim_harness.assets.splits import instance_ids_for

    instances = list(config.instances) or instance_ids_for(config.task, config.split)
    if not instances:
        raise ValueError(f"no instances for task {config.task!r} split {config.split!r}")
    n_states = -(-config.n_interactions // config.interactions_per_state)
    # Cycle through a seeded order of the instances: balanced, and state u's instance does
    # not depend on how many states are asked for (so appending keeps the sequence).
    order = np.random.default_rng(config.seed).permutation(len(instances))
    return [
        StateJob(
            u,
            instances[int(order[u % len(instances)])],
            config.task,
            int(config.seed * 1_000_003 + u),
            config.interactions_per_state,
            config.sampling,
        )
        for u in range(n_states)
    ]


class CollectWorkerInit:
    """A worker's environment, built from the collection's ``EnvConfig`` (a module-level
    callable: lambdas do not pickle into spawned workers)."""

    def __init__(self, env: EnvConfig):
        self.env = env

    def __call__(self) -> BimanualEnv:
        return BimanualEnv(self.env)


def run_state(env, job: StateJob):
    """Worker function: reset once, then ``job.n`` random interactions."""
    from sim_harness.recording import caption_of, record_step

    observation, _ = env.reset(seed=job.state_seed, options={"object": job.instance_id, "task": job.task})
    obs_id = f"{file_safe(job.instance_id)}-s{job.state_seed}"  # names a file: partnet:Box/1 -> partnet_Box_1
    records = []
    started = time.perf_counter()
    for k in range(job.n):
        seed = [job.state_seed, k]
        rng = np.random.default_rng(seed)
        (a1, a2), (i1, i2), how = sample_interaction(env, observation, rng, job.sampling)
        if job.record is not None and job.record.wants(job.unit * job.n + k):
            name = (job.task, job.instance_id, f"{job.state_seed}-{k}", f"collect-{how}")
            info, recorder = record_step(env, (a1, a2), caption_of(*name), job.record.film)
            recorder.save(job.record.video_path(*name))
        else:
            _, _, _, _, info = env.step((a1, a2))
        records.append(
            interaction_record(obs_id, f"{obs_id}-{k}", job, k, observation, a1, a2, i1, i2, info) | {"sampler": how}
        )
    return job.unit, observation, records, time.perf_counter() - started


def interaction_record(obs_id, record_id, job: StateJob, k, observation, a1, a2, i1, i2, info) -> dict:
    pixels = observation.point_pixels
    return {
        "id": record_id,
        "obs_id": obs_id,
        "task": job.task,
        "category": observation.meta["category"],
        "instance_id": job.instance_id,
        "seed": [job.state_seed, k],
        **action_fields((a1, a2)),
        "pull1": pull_direction_world(job.task, a1.rotation).tolist(),
        "pull2": pull_direction_world(job.task, a2.rotation).tolist(),
        "point_index1": i1,
        "point_index2": i2,
        "uv1": pixels[i1].tolist(),
        "uv2": pixels[i2].tolist(),
        **{
            k: info[k]
            for k in (
                "valid",
                "invalid_reason",
                "success",
                "raw_success",
                "solo1_success",
                "solo2_success",
                "joint_delta",
                "object_shift",
                "tilt_deg",
            )
        },
    }


def collect(
    config: CollectConfig,
    out_dir: str | Path,
    progress: Callable[[int, int, int, int], None] | None = None,
    backend: Backend = Backend(),
    record: RecordConfig | None = None,
) -> dict:
    """Run (or resume) a collection into ``out_dir``; returns counts and throughput.

    ``progress(done_states, total_states, n_interactions, n_valid)`` is called per state.
    ``backend`` says where the ``config.workers`` workers run and ``record`` which
    interactions are filmed (``sim_harness.recording``); neither changes the data.
    """
    get_task(config.task)
    writer = DatasetWriter(
        out_dir,
        {
            "task": config.task,
            "split": config.split,
            "n_points": 8192,
            "created_by": "biadapt collect",
            "config": _config_json(config),
        },
    )
    jobs = [
        dataclasses.replace(job, record=record) for job in plan_states(config) if job.unit not in writer.done_units()
    ]
    total = len(plan_states(config))
    done = total - len(jobs)
    counts = {"interactions": 0, "valid": 0, "successes": 0, "worker_seconds": 0.0}
    if progress:  # a resumed collection starts its bar where the last one stopped
        progress(done, total, 0, 0)
    started = time.perf_counter()
    with worker_pool(CollectWorkerInit(config.env), run_state, config.workers, backend) as pool:
        for unit, observation, records, seconds in pool.imap_unordered(jobs):
            writer.write_state(unit, observation, records)
            done += 1
            counts["interactions"] += len(records)
            counts["valid"] += sum(r["valid"] for r in records)
            counts["successes"] += sum(r["success"] for r in records)
            counts["worker_seconds"] += seconds
            if progress:
                progress(done, total, int(counts["interactions"]), int(counts["valid"]))
    counts["wall_seconds"] = time.perf_counter() - started
    return counts


def _config_json(config: CollectConfig) -> dict:
    """dataset.json's ``config``: the environment by its two switches, in the keys and order
    the format has always had (the file's bytes enter the training data's fingerprint,
    ``models.data.load_dataset``, so the same collection keeps the same fingerprint)."""
    data = asdict(config)
    del data["n_interactions"], data["env"]  # appending more is allowed; the rest must match
    switches = env_switches(config.env)
    return {
        **{k: data.pop(k) for k in ("task", "split", "interactions_per_state", "workers", "seed")},
        "dual_check": switches["dual_check"],
        "sampling": data.pop("sampling"),
        "depth_noise": switches["depth_noise"],
        **data,
    }
