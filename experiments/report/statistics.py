"""The report's numbers, from a run's episode rows: per-cell summaries (rate, Wilson
interval, hierarchical bootstrap interval, n, relabels, per category), what episodes ended
in, paired exact tests between methods and between budgets, the paper's rates and claims,
and the networks' held-out AUCs.  Nothing here renders or writes; the summaries are typed
records that serialise as the JSON files.

The Wilson interval counts episodes; but a cell's episodes are a few objects, the same ones
at every seed, and an episode's outcome is mostly fixed by its object and by the training
seed.  ``hierarchical_bootstrap`` resamples what would change on another run (seeds, then
objects within a seed, then episodes within an object), so its interval is the one a claim
about unseen objects and other seeds stands on: ``goals`` call two rows apart only where the
bootstrap interval of their paired difference excludes 0."""

from __future__ import annotations

import functools
import json
from collections import Counter
from dataclasses import dataclass
from typing import TypedDict

import numpy as np

from biadapt.checkpoint_layout import META_FILE
from biadapt.stats import rate_summary
from experiments.cells import (
    EFFICIENCY_METHODS,
    PAPER_TABLE1,
    PAPER_TASK_ORDER,
    TABLE2_SPLITS,
    efficiency_cell,
    planned_cells,
    table1_cell,
    table1_rows,
    table2_cell,
)
from experiments.rows import (
    DUALAFFORD_ROW,
    OURS_ROW,
    OURS_WO_AS_ROW,
    OURS_WO_AT_ROW,
    OURS_WO_FA_ROW,
    OURS_WO_FT_ROW,
)
from sim_harness.assets.instances import category_of
from sim_harness.tasks.base import SuccessCriteria


@dataclass(frozen=True)
class BootstrapSettings:
    """The hierarchical bootstrap's resamples, its random seed, and the interval's level (%)."""

    resamples: int = 2000
    seed: int = 0
    level: float = 95.0


BOOTSTRAP = BootstrapSettings()


def hierarchical_bootstrap(values, seeds, objects, settings: BootstrapSettings = BOOTSTRAP) -> list[float]:
    """Percentile interval (in %, of ``100 * mean(values)``) over resamples of the seeds, then
    of the objects within each drawn seed, then of the episodes within each drawn object,
    all with replacement; ``values`` are per episode (0/1 for a rate, -1/0/1 for a paired
    difference), ``seeds`` and ``objects`` say which seed and object each belongs to.

    Vectorised over resamples: an object's resampled episodes are drawn as the multinomial
    counts of its values (sequential binomials), which is what drawing its n episodes with
    replacement gives; the mean is over all drawn episodes, as the pooled rate is."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return [0.0, 100.0]
    levels, value_index = np.unique(values, return_inverse=True)
    seeds, objects = list(map(str, seeds)), list(map(str, objects))
    seed_ids = list(dict.fromkeys(seeds))
    units = sorted(dict.fromkeys(zip(seeds, objects, strict=True)), key=lambda u: seed_ids.index(u[0]))
    unit_index = {u: k for k, u in enumerate(units)}
    counts = np.zeros((len(units) + 1, len(levels)))  # the last unit: an empty slot's (no episodes)
    episode_unit = np.array([unit_index[u] for u in zip(seeds, objects, strict=True)])
    np.add.at(counts, (episode_unit, value_index.ravel()), 1)
    n_objects = np.array([sum(u[0] == s for u in units) for s in seed_ids])
    first_unit = np.concatenate([[0], np.cumsum(n_objects)[:-1]])
    # P(level k | not one of the levels before it), per unit: the multinomial as sequential binomials
    not_before = counts.sum(1, keepdims=True) - np.cumsum(counts, 1) + counts
    conditional = np.divide(counts, not_before, out=np.zeros_like(counts), where=not_before > 0)

    rng = np.random.default_rng(settings.seed)
    b, s, o = settings.resamples, len(seed_ids), int(n_objects.max())
    seed_draw = rng.integers(0, s, size=(b, s))
    drawn_objects = n_objects[seed_draw][..., None]  # (b, s, 1)
    slot = np.minimum((rng.random((b, s, o)) * drawn_objects).astype(np.int64), drawn_objects - 1)
    unit = np.where(np.arange(o) < drawn_objects, first_unit[seed_draw][..., None] + slot, len(units))
    left = counts.sum(1)[unit]  # episodes still to draw per drawn object
    episodes = left.sum(axis=(1, 2))
    total = np.zeros((b, s, o))
    for k in range(len(levels) - 1):
        p = conditional[unit, k]
        x = left * p  # an object all of one level draws it surely: only the others need a binomial
        mixed = (p > 0) & (p < 1)
        x[mixed] = rng.binomial(left[mixed].astype(np.int64), p[mixed])
        total += levels[k] * x
        left -= x
    total += levels[-1] * left
    means = total.sum(axis=(1, 2)) / np.maximum(episodes, 1)
    tail = (100.0 - settings.level) / 2
    lo, hi = np.percentile(100 * means, [tail, 100.0 - tail])
    return [float(lo), float(hi)]


def _bootstrap_rows(rows: list[dict], values) -> list[float]:
    """``hierarchical_bootstrap`` of per-row ``values``, grouped by the rows' seed (``replicate``:
    one group in a single run) and object (``instance_id``)."""
    seeds = tuple(str(r.get("replicate", 0)) for r in rows)
    objects = tuple(str(r.get("instance_id", "")) for r in rows)
    return list(_cached_bootstrap(tuple(map(float, values)), seeds, objects))


@functools.lru_cache(maxsize=4096)
def _cached_bootstrap(values: tuple, seeds: tuple, objects: tuple) -> tuple[float, ...]:
    """The same episodes get the same interval (a report summarises many cells twice: in its
    tables and ``cells.json``, and a seed's cells in its own report and the pooled one)."""
    return tuple(hierarchical_bootstrap(values, seeds, objects))


class CellSummary(TypedDict, total=False):
    """One cell: rate % of all episodes, its Wilson 95% interval (%), its hierarchical
    bootstrap 95% interval (``boot95``, %), n, successes, valid trials and dual-check
    relabels; ``outcomes`` on efficiency points, ``seed_rates`` when pooled, ``categories``
    (the same summary per novel category) on a table cell whose objects span several."""

    rate: float
    ci95: list[float]
    boot95: list[float]
    n: int
    successes: int
    valid: int
    relabelled: int
    outcomes: dict[str, int]
    seed_rates: list[float]
    categories: dict[str, CellSummary]


class PairedTest(TypedDict):
    """A against B on the same episodes: A's wins and losses, A - B in points, exact McNemar p,
    and the hierarchical bootstrap 95% interval of A - B (``boot95``, points)."""

    n: int
    wins: int
    losses: int
    difference: float
    p: float
    boot95: list[float]


def cell_summary(rows: list[dict]) -> CellSummary:
    s = rate_summary(sum(bool(r["success"]) for r in rows), len(rows))
    return {
        "rate": 100 * s["success_rate"],
        "ci95": [100 * s["ci95"][0], 100 * s["ci95"][1]],
        "boot95": _bootstrap_rows(rows, [bool(r["success"]) for r in rows]),
        "n": s["episodes"],
        "successes": s["successes"],
        "valid": sum(bool(r["valid"]) for r in rows),
        "relabelled": sum(bool(r["raw_success"]) and not bool(r["success"]) for r in rows),
    }


OUTCOME_ORDER = ("success", "relabelled", "dragged", "tilted", "short")  # then the invalid reasons


def outcome_class(row: dict, criteria: SuccessCriteria = SuccessCriteria()) -> str:
    """What an episode ended in: success; an invalid trial's reason; a two-hand success that
    one hand alone also achieves (relabelled); or a valid failure: the object dragged past
    ``max_object_shift``, tipped past ``max_tilt_deg``, or the joint short of its change."""
    if row["success"]:
        return "success"
    if not row["valid"]:
        return row["invalid_reason"]
    if row["raw_success"]:
        return "relabelled"
    if row["object_shift"] >= criteria.max_object_shift:
        return "dragged"
    if row["tilt_deg"] >= criteria.max_tilt_deg:
        return "tilted"
    return "short"


def outcome_counts(rows: list[dict]) -> dict[str, int]:
    """How many of ``rows`` ended in each ``outcome_class``: what says why a rate is what it is."""
    return dict(Counter(map(outcome_class, rows)))


def with_categories(rows: list[dict]) -> CellSummary:
    """``cell_summary``, and where the cell's objects span several categories (closing: box
    and pliers), the summary of each category's episodes beside it."""
    by_category: dict[str, list[dict]] = {}
    for row in rows:
        if "instance_id" in row:
            by_category.setdefault(category_of(row["instance_id"]), []).append(row)
    summary = cell_summary(rows)
    if len(by_category) > 1:
        summary["categories"] = {k: cell_summary(v) for k, v in sorted(by_category.items())}
    return summary


def per_instance(exp) -> dict:
    """Table I's successes per object, ``{task: {method: {instance: [successes, episodes]}}}``:
    where every row succeeds on the same objects and fails on the rest, a cell measures the
    objects, not the methods."""
    c = exp.config
    out: dict = {}
    for t in c.tasks:
        for m in table1_rows(c.table1, c.adapt.add_sources):
            counts: dict[str, list[int]] = {}
            for row in exp.cell_results(table1_cell(m, t, c.adapt.budget), c.eval.episodes):
                k = counts.setdefault(row["instance_id"], [0, 0])
                k[0] += bool(row["success"])
                k[1] += 1
            out.setdefault(t, {})[m] = dict(sorted(counts.items()))
    return out


def _with_outcomes(rows: list[dict]) -> CellSummary:
    return cell_summary(rows) | {"outcomes": outcome_counts(rows)}


def collect_summaries(exp) -> dict:
    c = exp.config
    b, n, n_eff = c.adapt.budget, c.eval.episodes, c.eval.efficiency_episodes

    def table2_summary(variant: str, task: str, split: str) -> CellSummary:
        rows = exp.cell_results(table2_cell(variant, task, split, b), n)
        return cell_summary(rows) if split == "train-test" else with_categories(rows)  # Train: training categories

    out = {
        "table1": {
            m: {t: with_categories(exp.cell_results(table1_cell(m, t, b), n)) for t in c.tasks}
            for m in table1_rows(c.table1, c.adapt.add_sources)
        },
        "table2": {
            v: {split: {t: table2_summary(v, t, split) for t in c.tasks} for split in TABLE2_SPLITS} for v in c.table2
        },
        "efficiency": {
            m: {
                t: [_with_outcomes(exp.cell_results(efficiency_cell(m, t, budget), n_eff)) for budget in c.budgets]
                for t in c.tasks
            }
            for m in EFFICIENCY_METHODS
        }
        if c.budgets
        else {},
    }
    out["cells"] = {cell.key: cell_summary(exp.cell_results(cell, k)) for cell, k in planned_cells(c).items()}
    return out


# (table, A, B, split): ours-wo-as is the paper's Ours; ours adds the loop's successful contacts as sources
PAIRED = (
    ("table1", OURS_WO_AS_ROW.key, DUALAFFORD_ROW.key, "novel-unseen"),
    ("table1", OURS_WO_AS_ROW.key, OURS_WO_AT_ROW.key, "novel-unseen"),  # the same interactions on the novel category
    ("table1", OURS_ROW.key, DUALAFFORD_ROW.key, "novel-unseen"),
    ("table2", OURS_WO_AS_ROW.key, OURS_WO_FA_ROW.key, "novel-seen"),
    ("table2", OURS_WO_AS_ROW.key, OURS_WO_FA_ROW.key, "novel-unseen"),
    ("table2", OURS_WO_FA_ROW.key, OURS_WO_AT_ROW.key, "novel-seen"),
    ("table2", OURS_WO_FA_ROW.key, OURS_WO_AT_ROW.key, "novel-unseen"),
    ("table2", OURS_ROW.key, OURS_WO_AS_ROW.key, "novel-unseen"),  # what the added sources add
    ("table2", OURS_WO_FT_ROW.key, OURS_WO_FA_ROW.key, "novel-unseen"),
)


def paired_test(a: list[dict], b: list[dict]) -> PairedTest:
    """A against B on the same episodes: wins (A succeeds, B fails), losses, the exact
    two-sided McNemar p-value (a binomial test on the discordant episodes), and the
    hierarchical bootstrap interval of A - B (episodes resampled as pairs, by A's seed and object)."""
    from scipy.stats import binomtest

    if [r["index"] for r in a] != [r["index"] for r in b]:
        raise ValueError("paired rows must cover the same episodes in the same order")
    wins = sum(bool(x["success"]) and not bool(y["success"]) for x, y in zip(a, b, strict=True))
    losses = sum(bool(y["success"]) and not bool(x["success"]) for x, y in zip(a, b, strict=True))
    p = binomtest(wins, wins + losses, 0.5).pvalue if wins + losses else 1.0
    boot = _bootstrap_rows(a, [int(bool(x["success"])) - int(bool(y["success"])) for x, y in zip(a, b, strict=True)])
    return {
        "n": len(a),
        "wins": wins,
        "losses": losses,
        "difference": 100 * (wins - losses) / len(a),
        "p": float(p),
        "boot95": boot,
    }


def paired_comparisons(exp) -> list[dict]:
    c = exp.config
    b, n = c.adapt.budget, c.eval.episodes
    out = []
    for table, first, second, split in PAIRED:
        methods = table1_rows(c.table1, c.adapt.add_sources) if table == "table1" else c.table2
        if first not in methods or second not in methods:
            continue
        for task in c.tasks:
            cells = [
                table1_cell(m, task, b) if table == "table1" else table2_cell(m, task, split, b)
                for m in (first, second)
            ]
            rows = [exp.cell_results(cell, n) for cell in cells]
            out.append({"a": first, "b": second, "split": split, "task": task, **paired_test(*rows)})
    return out


def against_paper(s: dict, tasks: tuple[str, ...]) -> list[dict]:
    """Each Table I cell the paper reports (Ours, DualAfford), against the paper's rate: our
    successes out of n under the exact two-sided binomial test of the paper's rate as the
    truth, and whether the paper's rate lies outside our bootstrap interval.  The paper gives
    no n, so its number is taken as exact; a small p says the two setups differ, not which is right."""
    from scipy.stats import binomtest

    out = []
    for method, rates in PAPER_TABLE1.items():
        if method not in s["table1"]:
            continue
        paper = dict(zip(PAPER_TASK_ORDER, rates, strict=True))
        for task in tasks:
            cell = s["table1"][method][task]
            p = binomtest(cell["successes"], cell["n"], paper[task] / 100).pvalue
            out.append(
                {
                    "method": method,
                    "task": task,
                    "rate": cell["rate"],
                    "ci95": cell["ci95"],
                    "boot95": cell["boot95"],
                    "n": cell["n"],
                    "paper": paper[task],
                    "outside_boot95": not cell["boot95"][0] <= paper[task] <= cell["boot95"][1],
                    "difference": cell["rate"] - paper[task],
                    "p": float(p),
                }
            )
    return out


def efficiency_steps(exp) -> dict:
    """Ours' curve tested on its own episodes (every budget runs the same seeded episodes):
    each budget against the one before it, and the largest budget against b = 0."""
    c = exp.config
    if len(c.budgets) < 2:
        return {}
    out = {}
    for task in c.tasks:
        rows = [exp.cell_results(efficiency_cell(OURS_ROW.key, task, b), c.eval.efficiency_episodes) for b in c.budgets]
        out[task] = {
            "steps": [
                {"from": c.budgets[k - 1], "to": c.budgets[k], **paired_test(rows[k], rows[k - 1])}
                for k in range(1, len(rows))
            ],
            "overall": {"from": c.budgets[0], "to": c.budgets[-1], **paired_test(rows[-1], rows[0])},
        }
    return out


def apart(boot95: list[float]) -> bool:
    """A above B: the bootstrap interval of A - B lies above 0."""
    return boot95[0] > 0


def goals(s: dict, tasks: tuple[str, ...], paired: list[dict], steps: dict) -> dict:
    """The paper's claims as yes / no per task, each on the hierarchical bootstrap interval
    of a paired difference (``apart``: it excludes 0, above it), Ours being the paper's
    method (``ours-wo-as``): Ours above DualAfford, and above DualAfford fine-tuned on the
    same interactions; the ablation order Ours > Ours w/o FA > Ours w/o AT (unseen
    instances); the adaptation's gain of at least 10 points over Ours w/o FA; and a curve
    that rises (the largest budget above b = 0, and no budget below the one before)."""
    rows = {(r["a"], r["b"], r["split"], r["task"]): r for r in paired}

    def claim(a: str, b: str, at_least: float = 0.0) -> dict[str, bool] | None:
        found = {t: rows.get((a, b, "novel-unseen", t)) for t in tasks}
        if not all(found.values()):
            return None
        return {t: apart(r["boot95"]) and r["difference"] >= at_least for t, r in found.items() if r}

    out = {}
    for name, comparison in (
        ("ours_above_dualafford", claim(OURS_WO_AS_ROW.key, DUALAFFORD_ROW.key)),
        ("ours_above_dualafford_finetuned_same_budget", claim(OURS_WO_AS_ROW.key, OURS_WO_AT_ROW.key)),
        ("adaptation_gain_10_points_unseen", claim(OURS_WO_AS_ROW.key, OURS_WO_FA_ROW.key, 10.0)),
        ("wo_fa_above_wo_at_unseen", claim(OURS_WO_FA_ROW.key, OURS_WO_AT_ROW.key)),
        ("added_sources_add_unseen", claim(OURS_ROW.key, OURS_WO_AS_ROW.key)),
    ):
        if comparison is not None:
            out[name] = comparison
    if "adaptation_gain_10_points_unseen" in out and "wo_fa_above_wo_at_unseen" in out:
        out["ablation_order_unseen"] = {
            t: apart(rows[(OURS_WO_AS_ROW.key, OURS_WO_FA_ROW.key, "novel-unseen", t)]["boot95"])
            and out["wo_fa_above_wo_at_unseen"][t]
            for t in tasks
        }
    if steps:
        out["efficiency_rises"] = {
            t: apart(steps[t]["overall"]["boot95"]) and not any(k["boot95"][1] < 0 for k in steps[t]["steps"])
            for t in tasks
        }
    return out


NETWORK_METRICS = ("c1_auc", "c2_auc", "affordance1_auc", "affordance2_auc")


def network_metrics(runs: list) -> list[dict]:
    """Each trained network's ranking quality (``meta.json`` ``metrics``: ROC AUC against the
    outcomes of held-out training instances), per seed: a baseline whose critics do not
    rank is not a fair baseline, so the report shows it beside the table it explains.  A
    committed run folder has no checkpoints; its ``checkpoints.json`` (``scripts/export_run.py``)
    keeps their metrics."""
    rows = []
    for run in runs:
        exported = run.dir / "checkpoints.json"
        records = json.loads(exported.read_text()) if exported.exists() else {}
        for model in run.models_needed():
            for task in run.config.tasks:
                meta = run.checkpoint_dir(model, task) / META_FILE
                if meta.exists():
                    metrics = json.loads(meta.read_text()).get("metrics", {})
                elif run.checkpoint_dir(model, task).name in records:
                    metrics = records[run.checkpoint_dir(model, task).name].get("metrics", {})
                else:
                    continue
                rows.append(
                    {
                        "seed": run.config.seed,
                        "model": model,
                        "task": task,
                        **{k: metrics.get(k) for k in NETWORK_METRICS},
                    }
                )
    return rows


def attach_seed_rates(pooled, per_seed: list) -> None:
    """Beside every pooled summary, the same cell's rate in each replicate (walks the tables)."""
    if isinstance(pooled, dict) and "rate" in pooled:
        pooled["seed_rates"] = [p["rate"] for p in per_seed]
        for category, summary in pooled.get("categories", {}).items():
            summary["seed_rates"] = [p["categories"][category]["rate"] for p in per_seed]
    elif isinstance(pooled, dict):
        for key in pooled:
            attach_seed_rates(pooled[key], [p[key] for p in per_seed])
    elif isinstance(pooled, list):
        for k, item in enumerate(pooled):
            attach_seed_rates(item, [p[k] for p in per_seed])
