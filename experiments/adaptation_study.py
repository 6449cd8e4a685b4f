"""Offline study of fine-tuning recipes on a run's adaptation loops (no server, no SAPIEN).

For each complete loop of a run's seed folder (``adapt/<contacts>/<task>/``: the records the
base model collected on novel-seen instances) and each recipe of a small grid, the base
checkpoint (``models/base-<task>``) is fine-tuned with ``models.finetune`` exactly as
``/adapt`` would, and the critics are judged by how they rank the loop's outcomes (ROC AUC,
``models.ranking``): **in-sample** (fitted on all the loop's trials, scored on them) and
**leave-one-seen-instance-out** (per instance, fitted on the other instances' trials and
scored on the held-out instance's; the out-of-fold scores are pooled into one AUC), beside
the base model's AUC on the same trials.  Pooling compares scores of different fits, and a
fold whose training trials hold no failure fits "everything succeeds" and scores its
instance high, failures included; so the held-out scores are also judged **within each
instance** (``same_instance``: the share of a held-out instance's (success, failure) pairs
ranked right, over all instances' pairs), which compares scores of one fit only.  The headline score is the pair score C1 * C2, the
key /propose ranks by; C1's and C2's own AUCs come with it.  Invalid trials count as
failures (they failed).  Intervals are percentile bootstraps over the loop's trials (the
difference to the base is paired: the same resampled trials).

Regulariser ``rehearsal`` fine-tunes with no other regulariser and mixes offline training
trials of the task (the run's ``data/<task>/``) into every step, weighted by ``reg_weight``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from biadapt.configuration import REGULARISERS

STUDY_REGULARISERS = (*REGULARISERS, "rehearsal")
SCORED = ("c1", "c2", "score")  # the critics at the executed actions, and their product (the ranking key)


@dataclass(frozen=True)
class Recipe:
    steps: int
    lr: float
    regulariser: str  # one of STUDY_REGULARISERS
    reg_weight: float

    @property
    def name(self) -> str:
        return f"{self.regulariser}-w{self.reg_weight:g}-s{self.steps}-lr{self.lr:g}"


@dataclass(frozen=True)
class StudyConfig:
    steps: tuple[int, ...] = (100, 300)
    lrs: tuple[float, ...] = (1e-4, 1e-3)
    regularisers: tuple[str, ...] = ("anchor", "l2", "rehearsal")
    reg_weights: tuple[float, ...] = (1.0,)
    contacts: tuple[str, ...] = ("mapped", "affordance")
    tasks: tuple[str, ...] | None = None  # None: every task with a complete loop
    rehearsal_batch: int = 64  # offline trials per step (rehearsal)
    bootstrap: int = 1000  # resamples of each interval
    seed: int = 0  # fine-tuning, scoring and bootstrap

    def __post_init__(self) -> None:
        unknown = [r for r in self.regularisers if r not in STUDY_REGULARISERS]
        if unknown:
            raise ValueError(f"regularisers {unknown} unknown; expected some of {', '.join(STUDY_REGULARISERS)}")
        if not (self.steps and self.lrs and self.regularisers and self.reg_weights and self.contacts):
            raise ValueError("steps, lrs, regularisers, reg_weights and contacts must each name at least one value")
        if min(self.steps) < 1 or min(self.lrs) <= 0 or min(self.reg_weights) < 0:
            raise ValueError("steps must be >= 1, lrs > 0 and reg_weights >= 0")
        if self.bootstrap < 100 or self.rehearsal_batch < 1:
            raise ValueError("bootstrap must be >= 100 and rehearsal_batch >= 1")

    def recipes(self) -> list[Recipe]:
        return [
            Recipe(s, lr, reg, w)
            for reg in self.regularisers
            for w in self.reg_weights
            for s in self.steps
            for lr in self.lrs
        ]


@dataclass
class Loop:
    """One complete adaptation loop: its records as ``models`` interactions, and per trial
    the instance it ran on."""

    contacts: str
    task: str
    path: Path
    interactions: list = field(repr=False)  # models.data.Interaction
    instances: list[str]
    counts: dict  # n, successes, invalid, top_ranked, instances


def find_loops(seed_dir: Path, config: StudyConfig) -> tuple[list[Loop], list[str]]:
    """The complete loops (``summary.json`` written and every interaction recorded) of the
    chosen contact sources and tasks, and a note for each loop folder left out."""
    from experiments.adaptation import InteractionLog
    from models.data import Interaction
    from sim_harness.assets.splits import instance_ids_for

    loops, skipped = [], []
    for contacts in config.contacts:
        for folder in sorted((seed_dir / "adapt" / contacts).glob("*")):
            task = folder.name
            if config.tasks is not None and task not in config.tasks:
                continue
            summary = folder / "summary.json"
            if not summary.exists():
                skipped.append(f"{contacts}/{task}: no summary.json (loop unfinished)")
                continue
            log = InteractionLog(folder)  # a finished loop's folders exist: nothing is written
            rows = [r for _, r in sorted(log.rows().items())]
            n = json.loads(summary.read_text())["n"]
            if len(rows) != n:
                skipped.append(f"{contacts}/{task}: {len(rows)} interactions recorded, summary says {n}")
                continue
            seen = set(instance_ids_for(task, "novel-seen"))
            outside = sorted({r["instance_id"] for r in rows} - seen)
            if outside:  # the study chooses recipes on novel-seen data only
                raise ValueError(f"{folder}: instances {outside[:3]} are not novel-seen for {task}")
            interactions = [
                Interaction(r.points, task, r.p1, r.R1, r.p2, r.R2, r.success, r.valid) for r in log.records(n)
            ]
            counts = {
                "n": n,
                "successes": sum(bool(r["success"]) for r in rows),
                "invalid": sum(not r["valid"] for r in rows),
                "top_ranked": sum(r["rank"] == 0 for r in rows),
                "instances": len({r["instance_id"] for r in rows}),
            }
            loops.append(Loop(contacts, task, folder, interactions, [r["instance_id"] for r in rows], counts))
    return loops, skipped


def auc_summary(scores: np.ndarray, labels: np.ndarray, base: np.ndarray | None, rng, n_boot: int) -> dict:
    """AUC with a bootstrap interval over trials; with ``base`` scores of the same trials,
    also the paired difference to it."""
    from models.ranking import roc_auc

    out: dict = {"auc": roc_auc(scores, labels)}
    if out["auc"] is None:
        return out
    base_auc = None if base is None else roc_auc(base, labels)  # defined wherever out["auc"] is: the same labels
    idx = rng.integers(len(labels), size=(n_boot, len(labels)))
    boots, diffs = [], []
    for i in idx:
        a = roc_auc(scores[i], labels[i])
        if a is None:
            continue
        boots.append(a)
        if base is not None:
            diffs.append(a - float(roc_auc(base[i], labels[i]) or 0.0))
    out["ci"] = [float(np.percentile(boots, 2.5)), float(np.percentile(boots, 97.5))]
    if base is not None:
        out["minus_base"] = out["auc"] - float(base_auc or 0.0)
        out["minus_base_ci"] = [float(np.percentile(diffs, 2.5)), float(np.percentile(diffs, 97.5))]
    return out


def _scores(model, interactions: list, seed: int) -> dict[str, np.ndarray]:
    from models.data import interactions_to_set
    from models.ranking import trial_scores

    s = trial_scores(model, interactions_to_set(interactions, model.task), seed)
    return {"c1": s["c1"], "c2": s["c2"], "score": s["c1"] * s["c2"]}


def _fit(base, interactions: list, recipe: Recipe, config: StudyConfig, offline):
    from models.finetune import finetune

    rehearsing = recipe.regulariser == "rehearsal"
    return finetune(
        base,
        interactions,
        steps=recipe.steps,
        lr=recipe.lr,
        seed=config.seed,
        regulariser="none" if rehearsing else recipe.regulariser,
        reg_weight=recipe.reg_weight,
        rehearsal=offline if rehearsing else None,
        rehearsal_weight=recipe.reg_weight,
        rehearsal_batch=config.rehearsal_batch,
    )


def study_loop(loop: Loop, base, offline, config: StudyConfig, tick: Callable[[str], None] = lambda _: None) -> dict:
    """The loop's AUCs before and after each recipe (see the module docstring); ``offline``
    is the task's offline training set (needed by rehearsal), ``tick`` is called after each fit."""
    labels = np.array([it.success for it in loop.interactions], bool)
    instances = np.array(loop.instances)
    groups = sorted(set(loop.instances))
    before = _scores(base, loop.interactions, config.seed)
    rng = np.random.default_rng(config.seed)
    result: dict = {
        "contacts": loop.contacts,
        "task": loop.task,
        "loop": str(loop.path),
        "counts": loop.counts,
        "labels": labels.astype(int).tolist(),
        "instances": loop.instances,
        "base": {k: auc_summary(before[k], labels, None, rng, config.bootstrap) for k in SCORED},
        "base_scores": {k: v.tolist() for k, v in before.items()},
        "recipes": {},
    }
    for recipe in config.recipes():
        fitted = _fit(base, loop.interactions, recipe, config, offline)
        in_sample = _scores(fitted, loop.interactions, config.seed)
        tick(f"{loop.contacts}/{loop.task} {recipe.name} in-sample")
        held_out = {k: np.zeros(len(labels), np.float32) for k in SCORED}
        for g in groups:
            fold = instances == g
            train = [it for it, out in zip(loop.interactions, fold, strict=True) if not out]
            test = [it for it, out in zip(loop.interactions, fold, strict=True) if out]
            scores = _scores(_fit(base, train, recipe, config, offline), test, config.seed)
            for k in SCORED:
                held_out[k][fold] = scores[k]
            tick(f"{loop.contacts}/{loop.task} {recipe.name} without {g}")
        result["recipes"][recipe.name] = {
            "same_instance": same_instance_auc(held_out["score"], before["score"], labels, instances),
            "recipe": asdict(recipe),
            "in_sample": {k: auc_summary(in_sample[k], labels, before[k], rng, config.bootstrap) for k in SCORED},
            "held_out": {k: auc_summary(held_out[k], labels, before[k], rng, config.bootstrap) for k in SCORED},
            "held_out_scores": {k: v.tolist() for k, v in held_out.items()},
            "mean_score_after": {
                "successes": _mean(in_sample["score"], labels),
                "failures": _mean(in_sample["score"], ~labels),
            },
        }
    return result


def same_instance_auc(scores: np.ndarray, base: np.ndarray, labels: np.ndarray, instances: np.ndarray) -> dict:
    """Over the (success, failure) pairs of the same instance: the share ``scores`` rank
    right (ties half), the base's share, and how many pairs there are (None: no such pair)."""
    counts = instance_pairs(scores, base, labels, instances)
    pairs = int(counts[:, 2].sum())
    if not pairs:
        return {"auc": None, "base_auc": None, "pairs": 0}
    return {"auc": counts[:, 0].sum() / pairs, "base_auc": counts[:, 1].sum() / pairs, "pairs": pairs}


def instance_pairs(scores: np.ndarray, base: np.ndarray, labels: np.ndarray, instances: np.ndarray) -> np.ndarray:
    """Per instance: (pairs ``scores`` rank right, pairs ``base`` ranks right, pairs), ties half."""
    rows = []
    for g in sorted(set(instances.tolist())):
        ok, bad = (instances == g) & labels, (instances == g) & ~labels
        rows.append([_ranked_right(scores, ok, bad), _ranked_right(base, ok, bad), int(ok.sum()) * int(bad.sum())])
    return np.array(rows, float).reshape(-1, 3)


def _ranked_right(scores: np.ndarray, ok: np.ndarray, bad: np.ndarray) -> float:
    diff = scores[ok][:, None] - scores[bad][None, :]
    return float((diff > 0).sum() + 0.5 * (diff == 0).sum())


def _mean(values: np.ndarray, mask: np.ndarray) -> float | None:
    return float(values[mask].mean()) if mask.any() else None


def fits_per_loop(loop: Loop, config: StudyConfig) -> int:
    return len(config.recipes()) * (1 + len(set(loop.instances)))


def run_study(
    seed_dir: Path, out: Path, config: StudyConfig, progress: Callable[[int, int, str], None] | None = None
) -> dict:
    """Every complete loop of ``seed_dir`` through the grid; writes ``config.json``,
    ``results.json`` and ``table.md`` to ``out`` and returns the results."""
    from models import load_dataset
    from models.checkpoint import code_version, load_checkpoint

    seed_dir = Path(seed_dir)
    loops, skipped = find_loops(seed_dir, config)
    if not loops:
        raise ValueError(f"{seed_dir} has no complete adaptation loop for {config.contacts} ({'; '.join(skipped)})")
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(
        json.dumps(
            {"seed_dir": str(seed_dir), "study": asdict(config), "code_version": code_version(), "skipped": skipped},
            indent=1,
        )
    )
    total = sum(fits_per_loop(loop, config) for loop in loops)
    done = 0

    def tick(what: str) -> None:
        nonlocal done
        done += 1
        if progress:
            progress(done, total, what)

    bases: dict = {}
    offline: dict = {}
    results = []
    for loop in loops:
        if loop.task not in bases:
            bases[loop.task] = load_checkpoint(seed_dir / "models" / f"base-{loop.task}")
            if "rehearsal" in config.regularisers:
                offline[loop.task] = load_dataset(seed_dir / "data" / loop.task, loop.task)
        results.append(study_loop(loop, bases[loop.task], offline.get(loop.task), config, tick))
        summary = {
            "seed_dir": str(seed_dir),
            "loops": results,
            "skipped": skipped,
            "pooled": pooled(results, config.bootstrap, config.seed),
        }
        (out / "results.json").write_text(json.dumps(summary))  # after each loop, so a long run shows progress
    (out / "table.md").write_text(markdown(summary))
    return summary


def pooled(results: list[dict], n_boot: int = 1000, seed: int = 0) -> dict:
    """Per recipe, over the loops: the mean held-out and in-sample pair-score AUC minus the
    base's (where defined; the held-out one with a bootstrap interval that resamples trials
    within each loop), on how many loops the held-out AUC beat the base, and the same-instance
    share minus the base's over all loops' pairs (interval: resampled instances)."""
    from models.ranking import roc_auc

    rng = np.random.default_rng(seed)
    out = {}
    for name in list(results[0]["recipes"]) if results else []:
        held_d = [r["recipes"][name]["held_out"]["score"].get("minus_base") for r in results]
        in_d = [r["recipes"][name]["in_sample"]["score"].get("minus_base") for r in results]
        defined = [r for r, d in zip(results, held_d, strict=True) if d is not None]
        arrays = [
            (
                np.array(r["recipes"][name]["held_out_scores"]["score"]),
                np.array(r["base_scores"]["score"]),
                np.array(r["labels"], bool),
            )
            for r in defined
        ]
        boots = []
        for _ in range(n_boot):
            diffs = []
            for held, base, labels in arrays:
                i = rng.integers(len(labels), size=len(labels))
                a, b = roc_auc(held[i], labels[i]), roc_auc(base[i], labels[i])
                if a is not None and b is not None:
                    diffs.append(a - b)
            if diffs:
                boots.append(np.mean(diffs))
        clusters = np.concatenate(
            [
                instance_pairs(
                    np.array(r["recipes"][name]["held_out_scores"]["score"]),
                    np.array(r["base_scores"]["score"]),
                    np.array(r["labels"], bool),
                    np.array(r["instances"]),
                )
                for r in results
            ]
        )
        clusters = clusters[clusters[:, 2] > 0]
        held_values = [d for d in held_d if d is not None]
        in_values = [d for d in in_d if d is not None]
        entry = {
            "loops": len(held_values),
            "held_out_minus_base": float(np.mean(held_values)) if held_values else None,
            "held_out_minus_base_ci": _percentiles(boots),
            "in_sample_minus_base": float(np.mean(in_values)) if in_values else None,
            "held_out_above_base": sum(d > 0 for d in held_values),
            "same_instance_pairs": int(clusters[:, 2].sum()),
            "same_instance_minus_base": None,
            "same_instance_minus_base_ci": None,
        }
        if len(clusters):
            entry["same_instance_minus_base"] = float((clusters[:, 0] - clusters[:, 1]).sum() / clusters[:, 2].sum())
            draws = rng.integers(len(clusters), size=(n_boot, len(clusters)))
            entry["same_instance_minus_base_ci"] = _percentiles(
                [(clusters[d, 0] - clusters[d, 1]).sum() / clusters[d, 2].sum() for d in draws]
            )
        out[name] = entry
    return out


def _percentiles(values: list) -> list[float] | None:
    return [float(np.percentile(values, 2.5)), float(np.percentile(values, 97.5))] if values else None


def _fmt(s: dict, key: str = "auc") -> str:
    if s.get(key) is None:
        return "n/a"
    ci = s["ci" if key == "auc" else "minus_base_ci"]
    sign = "+" if key != "auc" else ""
    return f"{s[key]:{sign}.2f} [{ci[0]:{sign}.2f}, {ci[1]:{sign}.2f}]"


def markdown(summary: dict) -> str:
    lines = [
        f"# Offline recipe study: {summary['seed_dir']}",
        "",
        "Critics' AUC against the loop's outcomes (invalid = failure). `score` = C1 * C2 (the ranking key); "
        "held-out = leave-one-seen-instance-out, out-of-fold scores pooled; [95% bootstrap over trials]; "
        "the difference to the base is paired. same-instance = the held-out scores' share of right-ranked "
        "(success, failure) pairs of one instance (scores of one fit), base's share in brackets, and the pairs.",
        "",
    ]
    for r in summary["loops"]:
        c = r["counts"]
        lines += [
            f"## {r['contacts']} / {r['task']}: n={c['n']}, {c['successes']} successes, {c['invalid']} invalid, "
            f"{c['top_ranked']} top-ranked executed, {c['instances']} instances",
            "",
            f"base: score {_fmt(r['base']['score'])}, C1 {_fmt(r['base']['c1'])}, C2 {_fmt(r['base']['c2'])}",
            "",
            "| recipe | in-sample score | in-sample C1 / C2 | held-out score | held-out - base | held-out C1 / C2 "
            "| same-instance (base) pairs |",
            "|---|---|---|---|---|---|---|",
        ]
        for name, rec in r["recipes"].items():
            ins, held = rec["in_sample"], rec["held_out"]
            lines.append(
                f"| {name} | {_fmt(ins['score'])} | {_auc(ins['c1'])} / {_auc(ins['c2'])} | {_fmt(held['score'])} "
                f"| {_fmt(held['score'], 'minus_base')} | {_auc(held['c1'])} / {_auc(held['c2'])} "
                f"| {_same(rec['same_instance'])} |"
            )
        lines.append("")
    lines += [
        "## Pooled over loops (mean pair-score AUC minus the base's)",
        "",
        "| recipe | loops | held-out - base [95%] | in-sample - base | loops held-out > base "
        "| same-instance - base [95%] (pairs) |",
        "|---|---|---|---|---|---|",
    ]
    for name, p in summary["pooled"].items():
        lines.append(
            f"| {name} | {p['loops']} | {_interval(p, 'held_out_minus_base')} | {_signed(p['in_sample_minus_base'])} "
            f"| {p['held_out_above_base']} | {_interval(p, 'same_instance_minus_base')} ({p['same_instance_pairs']}) |"
        )
    if summary["skipped"]:
        lines += ["", "Left out: " + "; ".join(summary["skipped"])]
    return "\n".join(lines) + "\n"


def _auc(s: dict) -> str:
    return "n/a" if s.get("auc") is None else f"{s['auc']:.2f}"


def _same(s: dict) -> str:
    return "n/a (0)" if s["auc"] is None else f"{s['auc']:.2f} ({s['base_auc']:.2f}) {s['pairs']}"


def _interval(p: dict, key: str) -> str:
    ci = p.get(f"{key}_ci")
    return _signed(p[key]) + ("" if ci is None else f" [{ci[0]:+.2f}, {ci[1]:+.2f}]")


def _signed(x: float | None) -> str:
    return "n/a" if x is None else f"{x:+.3f}"
