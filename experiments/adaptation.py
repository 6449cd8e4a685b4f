"""Few-shot adaptation on a novel category, driven through the client only.

The loop, per task: for each of ``budget`` interactions, reset on a seen instance (a seeded
cycle over the ``novel-seen`` instances of all the task's novel categories, so the budget is
the task's total, as in the paper: closing's two novel categories share its 50), ask ``/map`` for
candidate contact pairs (skipped when contacts come from the affordance heads), ``/propose``
with them, choose one action by the exploration rule, execute it, record the result.  Then
``/adapt`` fine-tunes the task's active version on the records into one adapted version per
task (``biadapt adapt --category`` restricts the loop to one novel category).

Exploration is over distinct actions: ``/map`` gives up to ``k_candidates`` distinct pairs
plus ``perturbations`` local variants of each, ``/propose`` the ``orientations`` best
orientations of each, ranked, and the rule picks one of the ``top_k`` best: ``softmax``
(default) draws it with probability proportional to score ** (1 / temperature)
(temperature 1 matches the critics' success probabilities; towards 0 it is greedy);
``epsilon`` executes a uniformly chosen one with probability ``epsilon``, else the best.
The draw is seeded per interaction.  ``greedy_after`` (None: off) makes the rule a
schedule by interaction index: the rule above for interactions ``0 .. greedy_after - 1``,
the best-ranked action from then on (exploring early, exploiting late).  A trial is
*explored* when it is not the best-ranked action; each loop writes how many were, and how
many were the best-ranked (``top_ranked``), to ``summary.json``.

Every interaction is executed with the same (base) model, and its choice depends on its
index and seed, never on the budget, so the first ``b`` records of a run are exactly what a
run with budget ``b`` would record: one loop serves every budget.
Interaction ``i`` of a task resets to the same instance and seed whichever contact source is
used, so the mapped and affordance loops are paired.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biadapt.configuration import REGULARISERS, FinetuneRecipe
from client import BiAdaptClient, InteractionRecord, explicit_source, map_then_propose, observed_source
from client.feasibility import feasible_ranks
from sim_harness.evaluate import Episode
from sim_harness.jsonl import append_json_lines, read_json_lines
from sim_harness.methods import CONTACT_SOURCES
from sim_harness.primitive import GripperAction

# What an adapted version changes (the Table II rows that take each away): ``all`` (the
# fine-tuned networks and, for mapped contacts with add_sources, the added sources),
# ``weights`` (the fine-tuned networks alone), ``sources`` (the added sources on the base
# networks: /adapt with 0 steps).
ADAPTED_PARTS = ("all", "weights", "sources")
EXPLORATION_RULES = ("softmax", "epsilon")


@dataclass(frozen=True)
class AdaptConfig:
    budget: int = 50  # interactions in all, on the seen instances of the novel categories
    exploration: str = "softmax"  # softmax | epsilon (see the module docstring)
    temperature: float = 1.0  # softmax: P(action) proportional to score ** (1 / temperature)
    epsilon: float = 0.2  # epsilon: chance of executing a random one of the top_k instead of the best
    top_k: int = 16  # actions the rule chooses among
    greedy_after: int | None = None  # interactions from this index on execute the best-ranked action
    # the rule chooses among the top_k actions that pass client.feasibility on the observed
    # cloud (all of them when none does): the loop's trials test grasps, not collisions
    feasible_only: bool = False
    k_candidates: int = 8  # distinct contact pairs asked of /map
    perturbations: int = 1  # local variants of each mapped pair asked of /map
    orientations: int = 2  # first-hand orientations per contact asked of /propose
    n_samples: int = 32  # orientations sampled per contact by /propose
    steps: int = FinetuneRecipe.steps  # fine-tuning steps of /adapt
    lr: float = FinetuneRecipe.lr
    regulariser: str = FinetuneRecipe.regulariser  # the fine-tuning recipe's other options (biadapt.configuration)
    reg_weight: float = FinetuneRecipe.reg_weight
    invalid_negatives: bool = FinetuneRecipe.invalid_negatives
    push_weight: float = FinetuneRecipe.push_weight
    rehearsal_weight: float = FinetuneRecipe.rehearsal_weight
    # contacts that adapt: the loop's successful mapped contacts join the task's supporting set
    # in the adapted version (so novel-unseen instances map from same-category sources too)
    add_sources: bool = True
    seed: int = 0
    timeout_s: float = 1800.0  # longest an /adapt job may go without progress

    def __post_init__(self) -> None:
        if self.budget < 1:
            raise ValueError(f"adapt.budget must be at least 1, got {self.budget}")
        if self.exploration not in EXPLORATION_RULES:
            raise ValueError(
                f"adapt.exploration must be one of {', '.join(EXPLORATION_RULES)}, got {self.exploration!r}"
            )
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"adapt.epsilon must be in [0, 1], got {self.epsilon}")
        if self.temperature <= 0:
            raise ValueError(f"adapt.temperature must be > 0, got {self.temperature}")
        if min(self.top_k, self.k_candidates, self.orientations, self.n_samples, self.steps) < 1:
            raise ValueError("adapt.top_k, k_candidates, orientations, n_samples and steps must be at least 1")
        if self.greedy_after is not None and (not isinstance(self.greedy_after, int) or self.greedy_after < 0):
            raise ValueError(f"adapt.greedy_after must be null or an integer >= 0, got {self.greedy_after!r}")
        if self.perturbations < 0:
            raise ValueError(f"adapt.perturbations must be >= 0, got {self.perturbations}")
        if self.regulariser not in REGULARISERS:
            raise ValueError(f"adapt.regulariser must be one of {', '.join(REGULARISERS)}, got {self.regulariser!r}")
        if min(self.reg_weight, self.push_weight, self.rehearsal_weight) < 0:
            raise ValueError("adapt.reg_weight, adapt.push_weight and adapt.rehearsal_weight must be >= 0")

    @property
    def recipe(self) -> dict:
        """The fine-tuning options /adapt takes besides steps, lr and seed."""
        return {
            "regulariser": self.regulariser,
            "reg_weight": self.reg_weight,
            "invalid_negatives": self.invalid_negatives,
            "push_weight": self.push_weight,
            "rehearsal_weight": self.rehearsal_weight,
        }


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
        raise ValueError(
            f"{category!r} has no novel-seen instances for task {task!r} (is it one of its novel categories?)"
        )
    scope = category or "all"
    order = np.random.default_rng(_derive_seed(seed, task, scope)).permutation(len(instances))
    return [
        Episode(i, instances[int(order[i % len(instances)])], task, _derive_seed(seed, task, scope, i))
        for i in range(budget)
    ]


def choose_action(scores: list[float], config: AdaptConfig, rng: np.random.Generator, index: int = 0) -> int:
    """The exploration rule at interaction ``index`` of the loop: the rank of the action to
    execute (0 = the best) among actions ranked by ``scores`` (best first)."""
    if not scores:
        raise ValueError("/propose returned no action")
    if config.greedy_after is not None and index >= config.greedy_after:
        return 0
    if config.exploration == "epsilon":
        return int(rng.integers(len(scores))) if rng.random() < config.epsilon else 0
    logits = np.log(np.clip(np.asarray(scores, float), 1e-12, None)) / config.temperature
    weights = np.exp(logits - logits.max())
    return int(rng.choice(len(scores), p=weights / weights.sum()))


def exploration_summary(rows: list[dict]) -> dict:
    """What a loop tried: how many trials were explored (not the best-ranked action) and how
    many executed the best-ranked one, how many distinct contact sources and candidates it
    executed, and the outcomes."""
    return {
        "n": len(rows),
        "explored": sum(r["rank"] > 0 for r in rows),
        "top_ranked": sum(r["rank"] == 0 for r in rows),
        "distinct_sources": len({r.get("source_id") for r in rows if r.get("source_id") is not None}),
        "perturbed": sum(bool(r.get("perturbation")) for r in rows),
        "successes": sum(bool(r["success"]) for r in rows),
        "invalid": sum(not r["valid"] for r in rows),
    }


class InteractionLog:
    """The loop's records on disk, appended one by one so an interrupted loop resumes.

    ``interactions.jsonl`` holds one line per interaction (actions, outcome, chosen rank);
    ``points/<index>.npz`` the observed cloud it was proposed on, and for a success
    ``sources/<index>.npz`` the robot's view cropped to the object with its two contact
    pixels (``client.observed_source``), both written before its line.
    """

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)
        (self.dir / "points").mkdir(parents=True, exist_ok=True)
        self.path = self.dir / "interactions.jsonl"

    def rows(self) -> dict[int, dict]:
        return {int(row["index"]): row for row in read_json_lines(self.path)}

    def append(
        self, row: dict, points: np.ndarray, source: dict[str, Any] | None = None
    ) -> None:  # source: arrays by name
        np.savez(self.dir / "points" / f"{row['index']}.npz", points=np.asarray(points, np.float32))
        if source is not None:
            (self.dir / "sources").mkdir(exist_ok=True)
            np.savez_compressed(self.dir / "sources" / f"{row['index']}.npz", **source)
        append_json_lines(self.path, [row])

    def sources(self, n: int) -> list:
        """The observed sources of the successes among the first ``n`` interactions, as
        /adapt takes them (``schemas.ExplicitSource``)."""
        out = []
        for i, row in sorted(self.rows().items()):
            path = self.dir / "sources" / f"{i}.npz"
            if i < n and row["success"] and path.exists():
                with np.load(path, allow_pickle=False) as z:
                    out.append(explicit_source(**{k: z[k] for k in z.files}, source_id=f"{row['instance_id']}.{i}"))
        return out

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
            out.append(
                InteractionRecord(
                    points,
                    np.array(r["p1"]),
                    np.array(r["R1"]),
                    np.array(r["p2"]),
                    np.array(r["R2"]),
                    bool(r["success"]),
                    bool(r.get("valid", True)),
                )
            )
        return out


def explore(
    client: BiAdaptClient,
    env,
    task: str,
    contacts: str,
    config: AdaptConfig,
    log: InteractionLog,
    category: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    version: str | None = None,
) -> list[dict]:
    """Run (or finish) the loop's interactions with ``version`` (default: the task's active
    one) answering; returns the rows."""
    if contacts not in CONTACT_SOURCES:
        raise ValueError(f"contacts must be one of {', '.join(CONTACT_SOURCES)}, got {contacts!r}")
    plan = plan_interactions(task, config.budget, config.seed, category)
    rows = log.rows()
    if progress:  # a resumed loop starts where it stopped
        progress(len(rows), len(plan))
    for episode in plan:
        if episode.index in rows:
            continue
        observation = env.reset(seed=episode.seed, options={"object": episode.instance_id, "task": task})[0]
        assert observation is not None  # the evaluation environment renders
        view = observation.robot_view()
        proposal = map_then_propose(
            client,
            view,
            task,
            contacts == "mapped",
            k=config.k_candidates,
            perturbations=config.perturbations,
            n_samples=config.n_samples,
            top_k=config.top_k,
            orientations=config.orientations,
            seed=episode.seed,
            version=version,
        )
        ranked = proposal.ranked
        passing = feasible_ranks(ranked.actions, view.points, task) if config.feasible_only else None
        allowed = passing or list(range(len(ranked.actions)))  # none passing: the rule chooses among all
        pick = choose_action(
            [ranked.actions[i].score for i in allowed], config, np.random.default_rng([episode.seed, 1]), episode.index
        )
        rank = allowed[pick]
        chosen = ranked.actions[rank]
        pair = proposal.pair_of(chosen)
        _, _, _, _, info = env.step((GripperAction(chosen.p1, chosen.R1), GripperAction(chosen.p2, chosen.R2)))
        row = {
            "index": episode.index,
            "instance_id": episode.instance_id,
            "seed": episode.seed,
            "contacts": contacts,
            "version": ranked.version,
            "rank": rank,
            "score": chosen.score,
            "n_actions": len(ranked.actions),
            **({} if passing is None else {"n_feasible": len(passing)}),
            "source_id": None if pair is None else pair.source_id,
            "perturbation": None if pair is None else pair.perturbation,
            "p1": chosen.p1.tolist(),
            "R1": chosen.R1.tolist(),
            "p2": chosen.p2.tolist(),
            "R2": chosen.R2.tolist(),
            **{k: info[k] for k in ("success", "valid", "invalid_reason", "joint_delta", "object_shift")},
        }
        source = (
            observed_source(observation, chosen.p1, chosen.p2) if info["success"] and contacts == "mapped" else None
        )
        log.append(row, observation.points, source)
        rows[episode.index] = row
        if progress:
            progress(len(rows), len(plan))
    done = [rows[i] for i in range(len(plan))]
    (log.dir / "summary.json").write_text(json.dumps(exploration_summary(done), indent=1))
    return done


def adapted_name(contacts: str, task: str, budget: int, category: str | None = None, part: str = "all") -> str:
    """Version name of an adapted checkpoint: after the contact source, task, the category
    when the loop ran on one alone, the budget, and the part it adapts when not all."""
    if part not in ADAPTED_PARTS:
        raise ValueError(f"part must be one of {', '.join(ADAPTED_PARTS)}, got {part!r}")
    scope = f"{task}-{category.replace(':', '_')}" if category else task  # partnet:Box -> partnet_Box
    return f"{contacts}-{scope}-b{budget}" + ("" if part == "all" else f"-{part}")


def adapted_on(task: str, category: str | None = None) -> str:
    """The label /adapt records for what a version was adapted on: the loop's categories."""
    from sim_harness.assets.splits import load_splits

    return (category or "_".join(load_splits().tasks[task].novel)).replace(":", "_")


def adapt_version(
    client: BiAdaptClient,
    base: str,
    task: str,
    category: str,
    log: InteractionLog,
    budget: int,
    name: str,
    config: AdaptConfig,
    contacts: str,
    part: str = "all",
    validation: list[InteractionRecord] | None = None,
) -> str:
    """/adapt ``base`` on the log's first ``budget`` interactions with the config's recipe,
    keep the result as a bundle in the log's ``bundles/``, and return its version name.
    With mapped contacts and ``add_sources``, the successes' observed contacts join the
    supporting set in the new version; ``part`` ``weights`` leaves them out, ``sources``
    trains 0 steps (the base networks with the sources).  A bundle already on disk is
    imported instead (resume).  The critics' AUC on the records (and on ``validation``
    trials), before and after, is in the version's meta under ``critics``."""
    bundle_path = log.dir / "bundles" / f"{name}.tar"
    if name in {v.name for v in client.checkpoints().versions}:
        return name
    if bundle_path.exists():
        client.import_checkpoint(bundle_path.read_bytes(), name)
        return name
    adds_sources = contacts == "mapped" and config.add_sources and part != "weights"
    if part == "sources" and not adds_sources:
        raise ValueError(f"{name}: a sources-only version needs mapped contacts and adapt.add_sources")
    job = client.adapt(
        category,
        task,
        log.records(budget),
        steps=0 if part == "sources" else config.steps,
        lr=config.lr,
        seed=config.seed,
        name=name,
        activate=False,
        recipe=config.recipe,
        validation=validation,
        sources=log.sources(budget) if adds_sources else None,
        base=base,
    )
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


def evaluate_version(server_url: str, env, version: str, policy: str, episodes: list[Episode]) -> list[dict]:
    """``episodes`` with ``policy`` (ours | dualafford | m-where2act) answered by ``version``
    (named in every request: the server's active versions stay as they are)."""
    from sim_harness.evaluate import PolicySpec, build_policy, run_episode

    acting = build_policy(PolicySpec(policy, server_url, version))
    return [run_episode(env, acting, e) for e in episodes]
