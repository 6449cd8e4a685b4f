"""``biadapt check physics``: do outcomes survive more solver iterations, or a finer time step?

A result measured in simulation is only as good as the solver's convergence: if an episode
succeeds at the chosen iterations and fails at four times as many, the table measures the
solver, not the policy.  So this reruns a fixed, seeded list of episodes per task with a
scripted policy (both hands, and each hand alone: the dual check) at the chosen settings
and at a refined reference: ``factor`` times their position and velocity iterations
(``refine="iterations"``), or the time step divided by ``factor`` with the same motion in
time (``refine="timestep"``); and reports the share of episodes whose outcome is the same.  The outcome of an episode is (success after the dual
check, validity, whether the dual check relabelled it).

Episodes cycle over the task's three evaluation splits (train-test, novel-seen,
novel-unseen), so every category of the task is in the sample.  No picture is rendered:
the scripted policies read the simulator, not the camera.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from sim_harness.evaluate import Episode, plan_episodes
from sim_harness.pool import worker_pool
from sim_harness.scene import PhysicsConfig

CHECK_SPLITS = ("train-test", "novel-seen", "novel-unseen")
CHECK_POLICIES = ("heuristic", "oracle")


def check_episodes(task: str, n: int, seed: int = 0) -> list[Episode]:
    """``n`` episodes of ``task``, taking the three evaluation splits in turn."""
    per_split = {split: plan_episodes(task, split, -(-n // len(CHECK_SPLITS)), seed) for split in CHECK_SPLITS}
    picked = [per_split[CHECK_SPLITS[i % len(CHECK_SPLITS)]][i // len(CHECK_SPLITS)] for i in range(n)]
    return [dataclasses.replace(episode, index=i) for i, episode in enumerate(picked)]


REFINEMENTS = ("iterations", "timestep")


def refined(physics: PhysicsConfig, factor: int, refine: str = "iterations") -> PhysicsConfig:
    """The reference settings: ``factor`` x the solver iterations, or the time step / ``factor``."""
    if refine == "timestep":
        return dataclasses.replace(physics, timestep=physics.timestep / factor)
    if refine == "iterations":
        return dataclasses.replace(
            physics,
            solver_position_iterations=physics.solver_position_iterations * factor,
            solver_velocity_iterations=physics.solver_velocity_iterations * factor,
        )
    raise ValueError(f"refine must be one of {', '.join(REFINEMENTS)}, got {refine!r}")


def outcome(info: dict) -> tuple[bool, bool, bool]:
    """(success, valid, relabelled by the dual check) of one episode's step info."""
    return bool(info["success"]), bool(info["valid"]), bool(info["raw_success"] and not info["success"])


@dataclass(frozen=True)
class _Job:
    episode: Episode
    physics: PhysicsConfig


class _CheckWorker:
    def __init__(self, policy: str):
        from sim_harness.evaluate import PolicySpec, build_policy

        self.policy = build_policy(PolicySpec(policy))
        self.envs: dict = {}

    def env(self, physics: PhysicsConfig):
        from sim_harness.env import BimanualEnv, EnvConfig

        if physics not in self.envs:
            self.envs[physics] = BimanualEnv(EnvConfig(physics=physics, render=False))
        return self.envs[physics]


class _WorkerFactory:
    def __init__(self, policy: str):
        self.policy = policy

    def __call__(self) -> _CheckWorker:
        return _CheckWorker(self.policy)


def _run_job(worker: _CheckWorker, job: _Job) -> tuple[_Job, dict]:
    env = worker.env(job.physics)
    episode = job.episode
    observation, _ = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": episode.task})
    info = env.step(worker.policy.act(env, observation, episode))[4]
    return job, {
        "instance_id": episode.instance_id,
        "seed": episode.seed,
        **{
            k: info[k]
            for k in (
                "success",
                "raw_success",
                "solo1_success",
                "solo2_success",
                "valid",
                "invalid_reason",
                "joint_delta",
            )
        },
    }


def check_physics(
    tasks: list[str],
    episodes: int,
    physics: PhysicsConfig = PhysicsConfig(),
    factor: int = 4,
    policy: str = "heuristic",
    workers: int = 1,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    refine: str = "iterations",
) -> dict:
    """Agreement per task between ``physics`` and its refinement (see ``refined``)."""
    if policy not in CHECK_POLICIES:
        raise ValueError(f"policy must be one of {', '.join(CHECK_POLICIES)}, got {policy!r}")
    if factor < 2:
        raise ValueError(f"factor must be at least 2, got {factor}")
    settings = {"chosen": physics, "more": refined(physics, factor, refine)}
    plans = {task: check_episodes(task, episodes, seed) for task in tasks}
    jobs = [_Job(e, p) for task in tasks for e in plans[task] for p in settings.values()]
    results: dict = {}
    with worker_pool(_WorkerFactory(policy), _run_job, workers) as pool:
        for job, info in pool.imap_unordered(jobs):
            results[(job.episode.task, job.episode.index, job.physics)] = info
            if progress:
                progress(len(results), len(jobs))
    report: dict = {
        "tasks": {},
        "policy": policy,
        "factor": factor,
        "refine": refine,
        "seed": seed,
        "physics": {name: dataclasses.asdict(p) for name, p in settings.items()},
        "episodes": {},
    }
    for task in tasks:
        rows = []
        for episode in plans[task]:
            chosen, more = (results[(task, episode.index, p)] for p in settings.values())
            rows.append(
                {
                    "index": episode.index,
                    "instance_id": episode.instance_id,
                    "seed": episode.seed,
                    "same": outcome(chosen) == outcome(more),
                    "chosen": chosen,
                    "more": more,
                }
            )
        same = sum(r["same"] for r in rows)
        report["tasks"][task] = {
            "agreement": same / len(rows),
            "episodes": len(rows),
            "successes": {name: sum(r[name]["success"] for r in rows) for name in settings},
        }
        report["episodes"][task] = rows
    report["min_agreement"] = min(t["agreement"] for t in report["tasks"].values())
    return report
