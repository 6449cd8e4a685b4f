"""The report's numbers, from a run's episode rows: per-cell summaries (rate, Wilson
interval, n, relabels), what episodes ended in, paired exact tests between methods and
between budgets, the paper's rates and claims, and the networks' held-out AUCs.  Nothing
here renders or writes; the summaries are typed records that serialise as the JSON files."""

from __future__ import annotations

import json
from collections import Counter
from typing import TypedDict

from biadapt.stats import rate_summary
from experiments.cells import (
    EFFICIENCY_METHODS,
    PAPER_TABLE1,
    PAPER_TASK_ORDER,
    TABLE2_SPLITS,
    efficiency_cell,
    planned_cells,
    table1_cell,
    table2_cell,
)
from sim_harness.tasks.base import SuccessCriteria


class CellSummary(TypedDict, total=False):
    """One cell: rate % of all episodes, its Wilson 95% interval (%), n, successes, valid
    trials and dual-check relabels; ``outcomes`` on efficiency points, ``seed_rates`` when pooled."""

    rate: float
    ci95: list[float]
    n: int
    successes: int
    valid: int
    relabelled: int
    outcomes: dict[str, int]
    seed_rates: list[float]


class PairedTest(TypedDict):
    """A against B on the same episodes: A's wins and losses, A - B in points, exact McNemar p."""

    n: int
    wins: int
    losses: int
    difference: float
    p: float


def cell_summary(rows: list[dict]) -> CellSummary:
    s = rate_summary(sum(bool(r["success"]) for r in rows), len(rows))
    return {
        "rate": 100 * s["success_rate"],
        "ci95": [100 * s["ci95"][0], 100 * s["ci95"][1]],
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


def per_instance(exp) -> dict:
    """Table I's successes per object, ``{task: {method: {instance: [successes, episodes]}}}``:
    where every row succeeds on the same objects and fails on the rest, a cell measures the
    objects, not the methods."""
    c = exp.config
    out: dict = {}
    for t in c.tasks:
        for m in c.table1:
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
    out = {
        "table1": {m: {t: cell_summary(exp.cell_results(table1_cell(m, t, b), n)) for t in c.tasks} for m in c.table1},
        "table2": {
            v: {
                s: {t: cell_summary(exp.cell_results(table2_cell(v, t, s, b), n)) for t in c.tasks}
                for s in TABLE2_SPLITS
            }
            for v in c.table2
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


PAIRED = (
    ("table1", "ours", "dualafford", "novel-unseen"),
    ("table2", "ours", "ours-wo-fa", "novel-seen"),
    ("table2", "ours", "ours-wo-fa", "novel-unseen"),
    ("table2", "ours-wo-fa", "ours-wo-at", "novel-seen"),
    ("table2", "ours-wo-fa", "ours-wo-at", "novel-unseen"),
    ("table2", "ours-wo-as", "ours-wo-fa", "novel-unseen"),
    ("table2", "ours-wo-ft", "ours-wo-fa", "novel-unseen"),
)


def paired_test(a: list[dict], b: list[dict]) -> PairedTest:
    """A against B on the same episodes: wins (A succeeds, B fails), losses, and the exact
    two-sided McNemar p-value (a binomial test on the discordant episodes)."""
    from scipy.stats import binomtest

    if [r["index"] for r in a] != [r["index"] for r in b]:
        raise ValueError("paired rows must cover the same episodes in the same order")
    wins = sum(bool(x["success"]) and not bool(y["success"]) for x, y in zip(a, b, strict=True))
    losses = sum(bool(y["success"]) and not bool(x["success"]) for x, y in zip(a, b, strict=True))
    p = binomtest(wins, wins + losses, 0.5).pvalue if wins + losses else 1.0
    return {"n": len(a), "wins": wins, "losses": losses, "difference": 100 * (wins - losses) / len(a), "p": float(p)}


def paired_comparisons(exp) -> list[dict]:
    c = exp.config
    b, n = c.adapt.budget, c.eval.episodes
    out = []
    for table, first, second, split in PAIRED:
        methods = c.table1 if table == "table1" else c.table2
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
    truth.  The paper gives no n, so its number is taken as exact; a small p says the two
    setups differ, not which is right."""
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
                    "n": cell["n"],
                    "paper": paper[task],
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
        rows = [exp.cell_results(efficiency_cell("ours", task, b), c.eval.efficiency_episodes) for b in c.budgets]
        out[task] = {
            "steps": [
                {"from": c.budgets[k - 1], "to": c.budgets[k], **paired_test(rows[k], rows[k - 1])}
                for k in range(1, len(rows))
            ],
            "overall": {"from": c.budgets[0], "to": c.budgets[-1], **paired_test(rows[-1], rows[0])},
        }
    return out


def goals(s: dict, tasks: tuple[str, ...], paired: list[dict], steps: dict) -> dict:
    """The paper's claims as yes / no per task.  Besides the two on rates, the adaptation's
    (paired, unseen instances, p < 0.05): Ours at least 10 points above Ours w/o FA; Ours
    w/o FA above Ours w/o AT; and a curve that rises (the largest budget above b = 0, and no
    budget significantly below the one before)."""
    t1, t2 = s["table1"], s["table2"]
    out = {}
    if "ours" in t1 and "dualafford" in t1:
        out["ours_above_dualafford_no_overlap"] = {
            t: t1["ours"][t]["ci95"][0] > t1["dualafford"][t]["ci95"][1] for t in tasks
        }
    if all(v in t2 for v in ("ours", "ours-wo-fa", "ours-wo-at")):
        u = {v: t2[v]["novel-unseen"] for v in ("ours", "ours-wo-fa", "ours-wo-at")}
        out["ablation_order_unseen"] = {
            t: u["ours"][t]["rate"] > u["ours-wo-fa"][t]["rate"] > u["ours-wo-at"][t]["rate"] for t in tasks
        }

    def significant(a: str, b: str, at_least: float) -> dict[str, bool] | None:
        rows = {r["task"]: r for r in paired if (r["a"], r["b"], r["split"]) == (a, b, "novel-unseen")}
        return {t: rows[t]["difference"] >= at_least and rows[t]["p"] < 0.05 for t in tasks} if rows else None

    for name, comparison in (
        ("adaptation_gain_10_points_unseen", significant("ours", "ours-wo-fa", 10.0)),
        ("wo_fa_above_wo_at_unseen", significant("ours-wo-fa", "ours-wo-at", 0.0)),
    ):
        if comparison is not None:
            out[name] = comparison
    if steps:
        out["efficiency_rises"] = {
            t: steps[t]["overall"]["difference"] > 0
            and steps[t]["overall"]["p"] < 0.05
            and not any(k["difference"] < 0 and k["p"] < 0.05 for k in steps[t]["steps"])
            for t in tasks
        }
    return out


NETWORK_METRICS = ("c1_auc", "c2_auc", "affordance1_auc", "affordance2_auc")


def network_metrics(runs: list) -> list[dict]:
    """Each trained network's ranking quality (``meta.json`` ``metrics``: ROC AUC against the
    outcomes of held-out training instances), per seed: a baseline whose critics do not
    rank is not a fair baseline, so the report shows it beside the table it explains."""
    rows = []
    for run in runs:
        for model in run.models_needed():
            for task in run.config.tasks:
                meta = run.checkpoint_dir(model, task) / "meta.json"
                if meta.exists():
                    metrics = json.loads(meta.read_text()).get("metrics", {})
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
    elif isinstance(pooled, dict):
        for key in pooled:
            attach_seed_rates(pooled[key], [p[key] for p in per_seed])
    elif isinstance(pooled, list):
        for k, item in enumerate(pooled):
            attach_seed_rates(item, [p[k] for p in per_seed])
