"""Tables, figures and raw JSON of an experiment, from its episode logs (``<run>/results/``).

Every rate is a percentage of all episodes of its cell (an invalid trial is a failure),
with the Wilson 95% interval and n beside it.  ``goals`` checks the paper's claims per task
(Ours above DualAfford, the ablation ordering, the adaptation's gain and a rising curve).
Two methods of one task and split run the same seeded episodes, so ``paired`` also compares
them episode by episode (exact McNemar test on the discordant episodes), which separates
methods that overlapping intervals cannot; ``against_paper`` tests Ours' and DualAfford's
cells against the paper's rates.  Every summary also counts its dual-check relabels (both
hands succeeded, but one hand alone did too), which is what moves the capping and uncapping
curves; each efficiency point also counts what its episodes ended in (``outcome_class``), which
is what says why a curve dips.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from biadapt.stats import rate_summary
from experiments.cells import (
    EFFICIENCY_METHODS,
    PAPER_TABLE1,
    PAPER_TASK_ORDER,
    TABLE1_ORACLES,
    TABLE2_SPLITS,
    efficiency_cell,
    planned_cells,
    table1_cell,
    table2_cell,
)
from experiments.config import run_harness
from sim_harness.tasks.base import SuccessCriteria

LABELS = {"heuristic": "Heuristic", "m-where2act": "M-Where2Act", "dualafford": "DualAfford", "ours": "Ours",
          "ours-wo-at": "Ours w/o AT", "ours-wo-fa": "Ours w/o FA", "ours-wo-as": "Ours w/o added sources",
          "ours-wo-ft": "Ours w/o fine-tuning", "oracle-grasps": "Oracle: annotated grasps"}


def cell_summary(rows: list[dict]) -> dict:
    s = rate_summary(sum(bool(r["success"]) for r in rows), len(rows))
    return {"rate": 100 * s["success_rate"], "ci95": [100 * s["ci95"][0], 100 * s["ci95"][1]], "n": s["episodes"],
            "successes": s["successes"], "valid": sum(bool(r["valid"]) for r in rows),
            "relabelled": sum(bool(r["raw_success"]) and not bool(r["success"]) for r in rows)}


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


def _fmt(s: dict) -> str:
    """Rate [Wilson 95%] (n), and over replicates the range of the per-seed rates beside it."""
    text = f"{s['rate']:.1f} [{s['ci95'][0]:.1f}, {s['ci95'][1]:.1f}] (n={s['n']})"
    if "seed_rates" in s:
        text += f" seeds {min(s['seed_rates']):.0f}-{max(s['seed_rates']):.0f}"
    return text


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


def _with_outcomes(rows: list[dict]) -> dict:
    return cell_summary(rows) | {"outcomes": outcome_counts(rows)}


def collect_summaries(exp) -> dict:
    c = exp.config
    b, n, n_eff = c.adapt.budget, c.eval.episodes, c.eval.efficiency_episodes
    out = {"table1": {m: {t: cell_summary(exp.cell_results(table1_cell(m, t, b), n)) for t in c.tasks} for m in c.table1},
           "table2": {v: {s: {t: cell_summary(exp.cell_results(table2_cell(v, t, s, b), n)) for t in c.tasks} for s in TABLE2_SPLITS}
                      for v in c.table2},
           "efficiency": {m: {t: [_with_outcomes(exp.cell_results(efficiency_cell(m, t, budget), n_eff)) for budget in c.budgets]
                              for t in c.tasks} for m in EFFICIENCY_METHODS} if c.budgets else {}}
    out["cells"] = {cell.key: cell_summary(exp.cell_results(cell, k)) for cell, k in planned_cells(c).items()}
    return out


PAIRED = (("table1", "ours", "dualafford", "novel-unseen"), ("table2", "ours", "ours-wo-fa", "novel-seen"),
          ("table2", "ours", "ours-wo-fa", "novel-unseen"), ("table2", "ours-wo-fa", "ours-wo-at", "novel-seen"),
          ("table2", "ours-wo-fa", "ours-wo-at", "novel-unseen"), ("table2", "ours-wo-as", "ours-wo-fa", "novel-unseen"),
          ("table2", "ours-wo-ft", "ours-wo-fa", "novel-unseen"))


def paired_test(a: list[dict], b: list[dict]) -> dict:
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
            cells = [table1_cell(m, task, b) if table == "table1" else table2_cell(m, task, split, b) for m in (first, second)]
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
            out.append({"method": method, "task": task, "rate": cell["rate"], "ci95": cell["ci95"], "n": cell["n"],
                        "paper": paper[task], "difference": cell["rate"] - paper[task], "p": float(p)})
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
        out[task] = {"steps": [{"from": c.budgets[k - 1], "to": c.budgets[k], **paired_test(rows[k], rows[k - 1])}
                               for k in range(1, len(rows))],
                     "overall": {"from": c.budgets[0], "to": c.budgets[-1], **paired_test(rows[-1], rows[0])}}
    return out


def goals(s: dict, tasks: tuple[str, ...], paired: list[dict], steps: dict) -> dict:
    """The paper's claims as yes / no per task.  Besides the two on rates, the adaptation's
    (paired, unseen instances, p < 0.05): Ours at least 10 points above Ours w/o FA; Ours
    w/o FA above Ours w/o AT; and a curve that rises (the largest budget above b = 0, and no
    budget significantly below the one before)."""
    t1, t2 = s["table1"], s["table2"]
    out = {}
    if "ours" in t1 and "dualafford" in t1:
        out["ours_above_dualafford_no_overlap"] = {t: t1["ours"][t]["ci95"][0] > t1["dualafford"][t]["ci95"][1] for t in tasks}
    if all(v in t2 for v in ("ours", "ours-wo-fa", "ours-wo-at")):
        u = {v: t2[v]["novel-unseen"] for v in ("ours", "ours-wo-fa", "ours-wo-at")}
        out["ablation_order_unseen"] = {t: u["ours"][t]["rate"] > u["ours-wo-fa"][t]["rate"] > u["ours-wo-at"][t]["rate"] for t in tasks}

    def significant(a: str, b: str, at_least: float) -> dict[str, bool] | None:
        rows = {r["task"]: r for r in paired if (r["a"], r["b"], r["split"]) == (a, b, "novel-unseen")}
        return {t: rows[t]["difference"] >= at_least and rows[t]["p"] < 0.05 for t in tasks} if rows else None

    for name, comparison in (("adaptation_gain_10_points_unseen", significant("ours", "ours-wo-fa", 10.0)),
                             ("wo_fa_above_wo_at_unseen", significant("ours-wo-fa", "ours-wo-at", 0.0))):
        if comparison is not None:
            out[name] = comparison
    if steps:
        out["efficiency_rises"] = {t: steps[t]["overall"]["difference"] > 0 and steps[t]["overall"]["p"] < 0.05
                                   and not any(k["difference"] < 0 and k["p"] < 0.05 for k in steps[t]["steps"])
                                   for t in tasks}
    return out


NETWORK_METRICS = ("c1_auc", "c2_auc", "affordance1_auc", "affordance2_auc")
NETWORK_USERS = {"base": "Ours, DualAfford and the ablations", "m2a": "M-Where2Act"}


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
                    rows.append({"seed": run.config.seed, "model": model, "task": task,
                                 **{k: metrics.get(k) for k in NETWORK_METRICS}})
    return rows


def _exploration(adapt) -> str:
    return f"softmax, temperature {adapt.temperature}" if adapt.exploration == "softmax" else f"epsilon {adapt.epsilon}"


def markdown(s: dict, exp, checks: dict, paired: list[dict], steps: dict, per_seed_paired: dict | None = None,
             networks: list[dict] | None = None, instances: dict | None = None) -> str:
    c = exp.config
    pooled = (f"Pooled over seeds {', '.join(map(str, c.seeds))} (each seed drives collection, training, adaptation and "
              "the evaluation episodes); 'seeds a-b' is the range of the per-seed rates. ") if c.seeds else ""
    lines = [f"# Experiment `{c.name}`", "",
             pooled + f"Simulation harness {run_harness(exp.dir)} (`sim_harness.HARNESS_VERSION`). "
             "Success rate % of all episodes, [Wilson 95% interval], (n episodes). "
             f"Adaptation budget {c.adapt.budget} interactions per task (shared by its novel categories), exploration {_exploration(c.adapt)} "
             f"over the top {c.adapt.top_k} of {c.adapt.k_candidates} distinct mapped pairs x {1 + c.adapt.perturbations} "
             f"x {c.adapt.orientations} orientations.", ""]
    if s["table1"]:
        lines += ["## Table I: unseen instances of novel categories", "", "| Method | " + " | ".join(c.tasks) + " |",
                  "|---" * (len(c.tasks) + 1) + "|"]
        methods = [m for m in s["table1"] if m not in TABLE1_ORACLES]
        lines += [f"| {LABELS[m]} | " + " | ".join(_fmt(s['table1'][m][t]) for t in c.tasks) + " |" for m in methods]
        for m, rates in PAPER_TABLE1.items():
            paper = dict(zip(PAPER_TASK_ORDER, rates, strict=True))
            lines.append(f"| {LABELS[m]} (paper) | " + " | ".join(f"{paper[t]:.2f}" for t in c.tasks) + " |")
        oracles = [m for m in s["table1"] if m in TABLE1_ORACLES]
        if oracles:
            lines.append("| *oracles: simulator knowledge a robot lacks* |" + " |" * len(c.tasks))
            lines += [f"| {LABELS[m]} | " + " | ".join(_fmt(s['table1'][m][t]) for t in c.tasks) + " |" for m in oracles]
        lines.append("")
        versus = against_paper(s, c.tasks)
        if versus:
            lines += ["Against the paper's Table I: ours - paper in points, and the exact binomial p of our successes "
                      "if the paper's rate were the truth (the paper gives no n).", "",
                      "| Method | " + " | ".join(c.tasks) + " |", "|---" * (len(c.tasks) + 1) + "|"]
            for m in dict.fromkeys(r["method"] for r in versus):
                rows = {r["task"]: r for r in versus if r["method"] == m}
                lines.append(f"| {LABELS[m]} | " + " | ".join(f"{rows[t]['difference']:+.1f} (p = {rows[t]['p']:.2g})" for t in c.tasks) + " |")
            lines.append("")
    if instances:
        lines += ["## Table I per object", "", "Successes / episodes of each Table I cell on each of its objects.", ""]
        for t, per_method in instances.items():
            objects = sorted({i for counts in per_method.values() for i in counts})
            lines += [f"**{t}**", "", "| Method | " + " | ".join(objects) + " |", "|---" * (len(objects) + 1) + "|"]
            lines += [f"| {LABELS[m]} | " + " | ".join("{}/{}".format(*counts[i]) if i in counts else "-" for i in objects) + " |"
                      for m, counts in per_method.items()]
            lines.append("")
    if s["table2"]:
        lines += ["## Table II: ablations", "", "Train: the base model, contacts mapped from the supporting set, on held-out instances of training categories "
                  "(one number per task, shared by the rows as in the paper).", "",
                  "| Method | split | " + " | ".join(c.tasks) + " |", "|---" * (len(c.tasks) + 2) + "|"]
        for v, per_split in s["table2"].items():
            for split in TABLE2_SPLITS:
                lines.append(f"| {LABELS[v]} | {split} | " + " | ".join(_fmt(per_split[split][t]) for t in c.tasks) + " |")
        lines.append("")
    if s["efficiency"]:
        lines += ["## Efficiency: unseen novel instances against the interaction budget", "",
                  "Success %, and in brackets the dual-check relabels (% of episodes): pairs whose two hands succeeded "
                  "but that one hand alone also completes, counted as failures.", "",
                  "| Method | task | n | " + " | ".join(f"b={b}" for b in c.budgets) + " |", "|---" * (len(c.budgets) + 3) + "|"]
        for m, per_task in s["efficiency"].items():
            for t, points in per_task.items():
                lines.append(f"| {LABELS[m]} | {t} | {points[0]['n']} | "
                             + " | ".join(f"{p['rate']:.1f} (+{100 * p['relabelled'] / p['n']:.0f})" for p in points) + " |")
        lines.append("")
    if steps:
        lines += ["Ours' curve, paired on its own episodes: each budget against the one before, A - B (p), "
                  f"and b={c.budgets[-1]} against b={c.budgets[0]}.", "",
                  "| task | " + " | ".join(f"{k['from']}->{k['to']}" for k in next(iter(steps.values()))["steps"])
                  + f" | {c.budgets[0]}->{c.budgets[-1]} |", "|---" * (len(c.budgets) + 1) + "|"]
        for t, per in steps.items():
            lines.append(f"| {t} | " + " | ".join(f"{k['difference']:+.1f} ({k['p']:.2g})" for k in per["steps"] + [per["overall"]]) + " |")
        lines += ["", "What Ours' episodes ended in at each budget (counts; valid failures: dragged, tilted, or short of the "
                  "joint change; relabelled: one hand alone also succeeded; the rest are invalid trials' reasons):", "",
                  "| task | outcome | " + " | ".join(f"b={b}" for b in c.budgets) + " |", "|---" * (len(c.budgets) + 2) + "|"]
        for t, points in s["efficiency"]["ours"].items():
            seen = {k for p in points for k in p["outcomes"]}
            for k in [k for k in OUTCOME_ORDER if k in seen] + sorted(seen - set(OUTCOME_ORDER)):
                lines.append(f"| {t} | {k} | " + " | ".join(str(p["outcomes"].get(k, 0)) for p in points) + " |")
        lines.append("")
    if paired:
        per_seed_paired = per_seed_paired or {}
        lines += ["## Paired comparisons", "",
                  "A and B ran the same seeded episodes: wins = A succeeded where B failed, losses = the reverse; "
                  "p = exact two-sided McNemar test on those discordant episodes"
                  + (" (pooled: the discordant episodes of every seed together; per seed: A - B and p of each seed)." if per_seed_paired else "."),
                  "", "| A | B | split | task | A - B (points) | wins / losses | p |" + (" per seed: A - B (p) |" if per_seed_paired else ""),
                  "|---|---|---|---|---|---|---|" + ("---|" if per_seed_paired else "")]
        for k, r in enumerate(paired):
            line = (f"| {LABELS[r['a']]} | {LABELS[r['b']]} | {r['split']} | {r['task']} | {r['difference']:+.1f} | "
                    f"{r['wins']} / {r['losses']} | {r['p']:.3g} |")
            if per_seed_paired:
                line += " " + ", ".join(f"{rows[k]['difference']:+.0f} ({rows[k]['p']:.2g})" for rows in per_seed_paired.values()) + " |"
            lines.append(line)
        lines.append("")
    if networks:
        lines += ["## Networks: ranking on held-out training instances", "",
                  "ROC AUC of each trained network's scores against the outcomes of the executed trials on held-out "
                  "instances of the training categories (0.5: no ranking; `meta.json` of each checkpoint). "
                  + "; ".join(f"`{m}`: {users}" for m, users in NETWORK_USERS.items()) + ".", "",
                  "| model | task | seed | " + " | ".join(NETWORK_METRICS) + " |", "|---" * (len(NETWORK_METRICS) + 3) + "|"]
        lines += [f"| {r['model']} | {r['task']} | {r['seed']} | "
                  + " | ".join("-" if r[k] is None else f"{r[k]:.3f}" for k in NETWORK_METRICS) + " |"
                  for r in sorted(networks, key=lambda r: (r["model"], PAPER_TASK_ORDER.index(r["task"]), r["seed"]))]
        lines.append("")
    if checks:
        lines += ["## Goals", ""] + [f"- {goal}: " + ", ".join(f"{t} {'yes' if ok else 'no'}" for t, ok in per.items())
                                     for goal, per in checks.items()] + [""]
    return "\n".join(lines)


def interval_error(summary: dict) -> list[float]:
    """A summary's Wilson interval as matplotlib's (below, above) error bar; a bound can sit a
    rounding error on the wrong side of the rate (at 0 or 100%), which matplotlib refuses."""
    return [max(summary["rate"] - summary["ci95"][0], 0.0), max(summary["ci95"][1] - summary["rate"], 0.0)]


def save_figure(fig, labelled_ax, ylabel: str, path: Path) -> None:
    """The report's figures end alike: y label and legend on one panel, then a PNG."""
    import matplotlib.pyplot as plt

    labelled_ax.set_ylabel(ylabel)
    labelled_ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def efficiency_figure(s: dict, exp, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks, budgets = exp.config.tasks, list(exp.config.budgets)
    fig, axes = plt.subplots(1, len(tasks), figsize=(3.4 * len(tasks), 3.2), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for method, colour in zip(EFFICIENCY_METHODS, ("#c44e52", "#4c72b0"), strict=True):
            points = s["efficiency"][method][task]
            rates = [p["rate"] for p in points]
            ax.plot(budgets, rates, "o-", color=colour, label=LABELS[method])
            ax.fill_between(budgets, [p["ci95"][0] for p in points], [p["ci95"][1] for p in points], color=colour, alpha=0.15)
            two_hands = [p["rate"] + 100 * p["relabelled"] / p["n"] for p in points]
            ax.plot(budgets, two_hands, ":", color=colour, label=f"{LABELS[method]}, with dual-check relabels")
        ax.set_title(f"{task} (n={points[0]['n']})", fontsize=10)
        ax.set_xlabel("interaction budget")
        ax.set_ylim(0, 100)
    save_figure(fig, axes[0][0], "success on unseen novel instances (%)", path)


def table1_figure(s: dict, exp, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    tasks, methods = exp.config.tasks, list(s["table1"])
    width = 0.8 / len(methods)
    fig, ax = plt.subplots(figsize=(1.6 * len(tasks) + 2, 3.2))
    for k, m in enumerate(methods):
        rates = np.array([s["table1"][m][t]["rate"] for t in tasks])
        err = np.array([interval_error(s["table1"][m][t]) for t in tasks]).T
        ax.bar(np.arange(len(tasks)) + k * width, rates, width, yerr=err, capsize=3, label=LABELS[m])
    ax.set_xticks(np.arange(len(tasks)) + width * (len(methods) - 1) / 2, tasks)
    ax.set_ylim(0, 100)
    ax.set_title("Unseen instances of novel categories (95% CI)")
    save_figure(fig, ax, "success rate (%)", path)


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


def write_results(exp, replicates: list | None = None) -> dict:
    """Writes ``<run>/results/`` and returns the summary the CLI prints.  With ``replicates``
    (the per-seed runs that ``exp`` pools), every cell also gets its per-seed rates and the
    paired tests are given per seed beside the pooled ones."""
    out = exp.results_dir
    out.mkdir(parents=True, exist_ok=True)
    s = collect_summaries(exp)
    paired = paired_comparisons(exp)
    steps = efficiency_steps(exp)
    checks = goals(s, exp.config.tasks, paired, steps)
    per_seed_paired = {}
    if replicates:
        attach_seed_rates(s, [collect_summaries(run) for run in replicates])
        per_seed_paired = {run.config.seed: paired_comparisons(run) for run in replicates}
        (out / "paired_per_seed.json").write_text(json.dumps(per_seed_paired, indent=1))
    table1 = {"table1": {m: {t: v["rate"] for t, v in per.items()} for m, per in s["table1"].items()},
              "n": {m: {t: v["n"] for t, v in per.items()} for m, per in s["table1"].items()}}
    (out / "table1.json").write_text(json.dumps(table1, indent=1))
    (out / "table2.json").write_text(json.dumps({"table2": s["table2"]}, indent=1))
    (out / "efficiency.json").write_text(json.dumps({"budgets": list(exp.config.budgets), "efficiency": s["efficiency"],
                                                      "ours_paired_steps": steps}, indent=1))
    (out / "cells.json").write_text(json.dumps(s["cells"], indent=1))
    (out / "goals.json").write_text(json.dumps(checks, indent=1))
    (out / "paired.json").write_text(json.dumps(paired, indent=1))
    (out / "paper.json").write_text(json.dumps(against_paper(s, exp.config.tasks), indent=1))
    (out / "config.json").write_text(json.dumps(exp.config.to_json(), indent=2))
    (out / "harness.json").write_text(json.dumps({"version": run_harness(exp.dir)}))
    networks = network_metrics(replicates or [exp])
    (out / "networks.json").write_text(json.dumps(networks, indent=1))
    instances = per_instance(exp) if s["table1"] else {}
    (out / "instances.json").write_text(json.dumps(instances, indent=1))
    from experiments.gallery import gallery_markdown

    (out / "tables.md").write_text(markdown(s, exp, checks, paired, steps, per_seed_paired, networks, instances)
                                   + gallery_markdown(exp, out, instances))
    figures = []
    if s["table1"]:
        table1_figure(s, exp, out / "table1.png")
        figures.append("table1.png")
    if s["efficiency"]:
        efficiency_figure(s, exp, out / "efficiency.png")
        figures.append("efficiency.png")
    return {"results": str(out), "figures": figures, **table1, "goals": checks}
