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

A scripted policy's grasps are not a learned method's.  ``replay`` instead takes recorded
episodes (``biadapt eval --out`` files, an experiment's ``episodes/``): each record's start
state (instance, seed) and its two actions are rerun at both settings, so the check covers
the very actions a table counted, whichever method chose them, with no network and no
picture.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from sim_harness.evaluate import Episode, plan_episodes
from sim_harness.jsonl import read_json_lines
from sim_harness.pool import worker_pool
from sim_harness.primitive import actions_from_fields
from sim_harness.scene import PhysicsConfig

CHECK_SPLITS = ("train-test", "novel-seen", "novel-unseen")
CHECK_POLICIES = ("heuristic", "oracle")


def validate_splits(splits: tuple[str, ...]) -> None:
    """ValueError unless ``splits`` is a non-empty selection of ``CHECK_SPLITS``."""
    if not splits or any(s not in CHECK_SPLITS for s in splits):
        raise ValueError(f"splits must be some of {', '.join(CHECK_SPLITS)}, got {', '.join(splits) or 'none'}")


def check_episodes(task: str, n: int, seed: int = 0, splits: tuple[str, ...] = CHECK_SPLITS) -> list[Episode]:
    """``n`` episodes of ``task``, taking ``splits`` in turn (a setting is chosen without
    novel-unseen: pass train-test and novel-seen only)."""
    validate_splits(splits)
    per_split = {split: plan_episodes(task, split, -(-n // len(splits)), seed) for split in splits}
    picked = [per_split[splits[i % len(splits)]][i // len(splits)] for i in range(n)]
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


ACTION_FIELDS = ("p1", "R1", "p2", "R2")


def replayed_episodes(
    paths: list[Path], tasks: list[str], n: int | None = None
) -> dict[str, list[tuple[Episode, dict]]]:
    """Per task, up to ``n`` recorded episodes of ``paths`` (jsonl or .jsonl.gz evaluation
    records) with the record each replays; numbered in order, so two files never collide."""
    plans: dict[str, list[tuple[Episode, dict]]] = {task: [] for task in tasks}
    for path in paths:
        rows = read_json_lines(path)
        if not rows:
            raise ValueError(f"{path}: no episode records (a `biadapt eval --out` file is expected)")
        for row in rows:
            missing = [k for k in ("task", "instance_id", "seed", *ACTION_FIELDS) if k not in row]
            if missing:
                raise ValueError(f"{path}: a record lacks {', '.join(missing)}; only evaluation records replay")
            plan = plans.get(row["task"])
            if plan is None or (n is not None and len(plan) >= n):
                continue
            source = {"file": Path(path).name, "index": row.get("index"), "success": row.get("success")}
            plan.append(
                (Episode(len(plan), row["instance_id"], row["task"], int(row["seed"])), {**row, "source": source})
            )
    return {task: plan for task, plan in plans.items() if plan}


@dataclass(frozen=True)
class _Job:
    episode: Episode
    physics: PhysicsConfig
    record: dict | None = None  # a recorded episode whose actions replace the policy's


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
    if job.record is None:
        actions = worker.policy.act(env, observation, episode)
    else:
        actions = actions_from_fields(job.record)
    info = env.step(actions)[4]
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
                "object_shift",
                "tilt_deg",
            )
        },
    }


def check_physics(
    tasks: list[str],
    episodes: int | None,
    physics: PhysicsConfig = PhysicsConfig(),
    factor: int = 4,
    policy: str = "heuristic",
    workers: int = 1,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    refine: str = "iterations",
    splits: tuple[str, ...] = CHECK_SPLITS,
    replay: list[Path] | None = None,
) -> dict:
    """Agreement per task between ``physics`` and its refinement (see ``refined``): of
    ``episodes`` scripted episodes per task, or of the records in ``replay`` (all of them
    when ``episodes`` is None)."""
    if policy not in CHECK_POLICIES:
        raise ValueError(f"policy must be one of {', '.join(CHECK_POLICIES)}, got {policy!r}")
    if factor < 2:
        raise ValueError(f"factor must be at least 2, got {factor}")
    settings = {"chosen": physics, "more": refined(physics, factor, refine)}
    plans: dict[str, list[tuple[Episode, dict | None]]]
    if replay:
        plans = {task: list(plan) for task, plan in replayed_episodes(replay, tasks, episodes).items()}
        if not plans:
            raise ValueError(f"no records of {', '.join(tasks)} in {', '.join(map(str, replay))}")
    else:
        if episodes is None:
            raise ValueError("episodes is required unless recorded episodes are replayed")
        plans = {task: [(e, None) for e in check_episodes(task, episodes, seed, splits)] for task in tasks}
    jobs = [_Job(e, p, record) for plan in plans.values() for e, record in plan for p in settings.values()]
    results: dict = {}
    with worker_pool(_WorkerFactory(policy), _run_job, workers) as pool:
        for job, info in pool.imap_unordered(jobs):
            results[(job.episode.task, job.episode.index, job.physics)] = info
            if progress:
                progress(len(results), len(jobs))
    report: dict = {
        "tasks": {},
        "policy": "replay" if replay else policy,
        "factor": factor,
        "refine": refine,
        "seed": seed,
        "splits": list(splits),
        "physics": {name: dataclasses.asdict(p) for name, p in settings.items()},
        "episodes": {},
    }
    if replay:
        report |= {"replayed": [str(p) for p in replay], "seed": None, "splits": None}
    for task, plan in plans.items():
        rows = []
        for episode, record in plan:
            chosen, more = (results[(task, episode.index, p)] for p in settings.values())
            rows.append(
                {
                    "index": episode.index,
                    "instance_id": episode.instance_id,
                    "seed": episode.seed,
                    **({"source": record["source"]} if record else {}),
                    "same": outcome(chosen) == outcome(more),
                    "chosen": chosen,
                    "more": more,
                }
            )
        same = sum(r["same"] for r in rows)
        report["tasks"][task] = {
            "agreement": same / len(rows),
            "episodes": len(rows),
            "objects": len({r["instance_id"] for r in rows}),
            # An episode's outcome is mostly its object's: where the disagreements sit.
            "disagreeing_objects": sorted({r["instance_id"] for r in rows if not r["same"]}),
            "successes": {name: sum(r[name]["success"] for r in rows) for name in settings},
        }
        report["episodes"][task] = rows
    report["min_agreement"] = min(t["agreement"] for t in report["tasks"].values())
    return report
