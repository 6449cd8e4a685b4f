"""Few-shot adaptation on a novel category, driven through the client only.

The loop, per task: for each of ``budget`` interactions, reset on a seen instance (a seeded
cycle over the ``novel-seen`` instances of all the task's novel categories, so the budget is
the task's total, as in the paper: closing's two novel categories share its 50), ask ``/map`` for
candidate contact pairs (skipped when contacts come from the affordance heads), ``/propose``
with them, choose one action by the exploration rule, execute it, record the result.  Then
``/adapt`` fine-tunes the task's active version on the records into one adapted version per
task (``biadapt adapt --category`` restricts the loop to one novel category).

Exploration rule: with probability ``epsilon`` (default 0.2) execute a uniformly chosen
action among the ``top_k`` ranked by ``/propose``, otherwise the best one; the draw is
seeded per interaction.

Every interaction is executed with the same (base) model, so the first ``b`` records of a
run are exactly what a run with budget ``b`` would record: one loop serves every budget.
Interaction ``i`` of a task resets to the same instance and seed whichever contact source is
used, so the mapped and affordance loops are paired.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from client import BiAdaptClient, InteractionRecord
from sim_harness.jsonl import append_json_lines, read_json_lines
from sim_harness.evaluate import Episode
from sim_harness.primitive import GripperAction

CONTACT_SOURCES = ("mapped", "affordance")


@dataclass(frozen=True)
class AdaptConfig:
    budget: int = 50  # interactions on the seen instances of each novel category
    epsilon: float = 0.2  # chance of executing a random one of the top_k instead of the best
    top_k: int = 5
    k_candidates: int = 8  # contact pairs asked of /map
    n_samples: int = 32  # orientations sampled per contact by /propose
    steps: int = 100  # fine-tuning steps of /adapt
    lr: float = 1e-4
    seed: int = 0
    timeout_s: float = 1800.0  # longest wait for one /adapt job

    def __post_init__(self) -> None:
        if self.budget < 1:
            raise ValueError(f"adapt.budget must be at least 1, got {self.budget}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"adapt.epsilon must be in [0, 1], got {self.epsilon}")
        if self.top_k < 1 or self.k_candidates < 1 or self.n_samples < 1 or self.steps < 1:
            raise ValueError("adapt.top_k, k_candidates, n_samples and steps must be at least 1")


def _derive_seed(*parts: int | str) -> int:
    """A 31-bit seed from a mix of ints and names (stable across processes, unlike hash())."""
    words = [p if isinstance(p, int) else zlib.crc32(p.encode()) for p in parts]
    return int(np.random.SeedSequence(words).generate_state(1)[0] & 0x7FFFFFFF)


def plan_interactions(task: str, budget: int, seed: int = 0, category: str | None = None) -> list[Episode]:
    """The resets of the loop: a seeded cycle over the novel-seen instances of the task's novel
    categories (only ``category``'s when given)."""
    from sim_harness.assets import category_of
    from sim_harness.assets.splits import instance_ids_for

    instances = [i for i in instance_ids_for(task, "novel-seen") if category in (None, category_of(i))]
    if not instances:
        raise ValueError(f"{category!r} has no novel-seen instances for task {task!r} (is it one of its novel categories?)")
    scope = category or "all"
    order = np.random.default_rng(_derive_seed(seed, task, scope)).permutation(len(instances))
    return [Episode(i, instances[int(order[i % len(instances)])], task, _derive_seed(seed, task, scope, i)) for i in range(budget)]


def choose_action(n_actions: int, epsilon: float, rng: np.random.Generator) -> int:
    """The exploration rule: the rank of the action to execute (0 = the best)."""
    if n_actions < 1:
        raise ValueError("/propose returned no action")
    return int(rng.integers(n_actions)) if rng.random() < epsilon else 0


class InteractionLog:
    """The loop's records on disk, appended one by one so an interrupted loop resumes.

    ``interactions.jsonl`` holds one line per interaction (actions, outcome, chosen rank);
    ``points/<index>.npz`` the observed cloud it was proposed on, written before its line.
    """

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)
        (self.dir / "points").mkdir(parents=True, exist_ok=True)
        self.path = self.dir / "interactions.jsonl"

    def rows(self) -> dict[int, dict]:
        return {int(row["index"]): row for row in read_json_lines(self.path)}

    def append(self, row: dict, points: np.ndarray) -> None:
        np.savez(self.dir / "points" / f"{row['index']}.npz", points=np.asarray(points, np.float32))
        append_json_lines(self.path, [row])

    def records(self, n: int) -> list[InteractionRecord]:
        """The first ``n`` interactions, in order, as /adapt takes them."""
        rows = self.rows()
        missing = [i for i in range(n) if i not in rows]
        if missing:
            raise ValueError(f"{self.dir}: interactions {missing[:5]} not recorded yet (run the loop first)")
        out = []
        for i in range(n):
            r = rows[i]
            with np.load(self.dir / "points" / f"{i}.npz", allow_pickle=False) as z:
                points = z["points"]
            out.append(InteractionRecord(points, np.array(r["p1"]), np.array(r["R1"]), np.array(r["p2"]), np.array(r["R2"]), bool(r["success"])))
        return out


def explore(client: BiAdaptClient, env, task: str, contacts: str, config: AdaptConfig, log: InteractionLog,
            category: str | None = None, progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """Run (or finish) the loop's interactions with the task's active version; returns the rows."""
    if contacts not in CONTACT_SOURCES:
        raise ValueError(f"contacts must be one of {', '.join(CONTACT_SOURCES)}, got {contacts!r}")
    plan = plan_interactions(task, config.budget, config.seed, category)
    rows = log.rows()
    for episode in plan:
        if episode.index in rows:
            continue
        observation = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": task})[0].robot_view()
        candidates = None
        if contacts == "mapped":
            candidates = client.map_observation(observation, task, k=config.k_candidates, seed=episode.seed).candidates()
        ranked = client.propose(observation.points, task, candidates, n_samples=config.n_samples, top_k=config.top_k, seed=episode.seed)
        rank = choose_action(len(ranked.actions), config.epsilon, np.random.default_rng([episode.seed, 1]))
        chosen = ranked.actions[rank]
        _, _, _, _, info = env.step((GripperAction(chosen.p1, chosen.R1), GripperAction(chosen.p2, chosen.R2)))
        row = {"index": episode.index, "instance_id": episode.instance_id, "seed": episode.seed, "contacts": contacts,
               "version": ranked.version, "rank": rank, "score": chosen.score,
               "p1": chosen.p1.tolist(), "R1": chosen.R1.tolist(), "p2": chosen.p2.tolist(), "R2": chosen.R2.tolist(),
               **{k: info[k] for k in ("success", "valid", "invalid_reason", "joint_delta", "object_shift")}}
        log.append(row, observation.points)
        rows[episode.index] = row
        if progress:
            progress(len(rows), len(plan))
    return [rows[i] for i in range(len(plan))]


def adapted_name(contacts: str, task: str, budget: int, category: str | None = None) -> str:
    """Version name of an adapted checkpoint: after the contact source, task, the category
    when the loop ran on one alone, and the budget."""
    if category:
        return f"{contacts}-{task}-{category.replace(':', '_')}-b{budget}"  # partnet:Box -> partnet_Box
    return f"{contacts}-{task}-b{budget}"


def adapted_on(task: str, category: str | None = None) -> str:
    """The label /adapt records for what a version was adapted on: the loop's categories."""
    from sim_harness.assets.splits import load_splits

    return (category or "_".join(load_splits().tasks[task].novel)).replace(":", "_")


def adapt_version(client: BiAdaptClient, base: str, task: str, category: str, records: list[InteractionRecord], name: str,
                  config: AdaptConfig, bundle_path: str | Path) -> str:
    """Fine-tune ``base`` on ``records`` via /adapt, keep the result as a bundle on disk, and
    return its version name.  A bundle already on disk is imported instead (resume)."""
    bundle_path = Path(bundle_path)
    if name in {v.name for v in client.checkpoints().versions}:
        return name
    if bundle_path.exists():
        client.import_checkpoint(bundle_path.read_bytes(), name)
        return name
    client.activate(base)  # /adapt fine-tunes the task's active version
    job = client.adapt(category, task, records, steps=config.steps, lr=config.lr, seed=config.seed, name=name, activate=False)
    client.wait_adapt(job.job_id, timeout=config.timeout_s)
    bundle_path.parent.mkdir(parents=True, exist_ok=True)
    partial = bundle_path.with_suffix(".partial")
    partial.write_bytes(client.export_checkpoint(name))
    partial.replace(bundle_path)
    return name



def category_episodes(task: str, split: str, category: str | None, n: int, seed: int = 0) -> list[Episode]:
    """The first ``n`` episodes of the task's fixed list for ``split`` that fall on ``category``
    (None: the list itself)."""
    from sim_harness.assets import category_of
    from sim_harness.assets.splits import instance_ids_for
    from sim_harness.evaluate import plan_episodes

    if category is None:
        return plan_episodes(task, split, n, seed)
    cycle = len(instance_ids_for(task, split))  # every cycle of the list visits each instance once
    mine = [e for e in plan_episodes(task, split, n * cycle, seed) if category_of(e.instance_id) == category]
    if len(mine) < n:
        raise ValueError(f"{category!r} has no {split} instances for task {task!r}")
    return mine[:n]


def evaluate_version(server_url: str, client: BiAdaptClient, env, version: str, policy: str, episodes: list[Episode]) -> list[dict]:
    """Make ``version`` active and run ``episodes`` with ``policy`` (ours | dualafford | m-where2act)."""
    from sim_harness.evaluate import PolicySpec, build_policy, run_episode

    client.activate(version)
    acting = build_policy(PolicySpec(policy, server_url))
    return [run_episode(env, acting, e) for e in episodes]
