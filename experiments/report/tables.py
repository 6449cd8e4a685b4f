"""The report's Markdown (``tables.md``): Table I (with the paper's rows and the test
against them, per object), Table II, the efficiency curve and its outcomes, the paired
comparisons, the networks' AUCs and the goals, from ``statistics``' summaries."""

from __future__ import annotations

from experiments.cells import PAPER_TABLE1, PAPER_TASK_ORDER, TABLE1_ORACLES, TABLE2_SPLITS
from experiments.config import run_harness
from experiments.report.statistics import BOOTSTRAP, NETWORK_METRICS, OUTCOME_ORDER, against_paper
from experiments.rows import LABELS, OURS_ROW, OURS_WO_AS_ROW, OURS_WO_AT_ROW

NETWORK_USERS = {"base": "Ours, DualAfford and the ablations", "m2a": "M-Where2Act"}


def _fmt(s: dict) -> str:
    """Rate [Wilson 95%] {bootstrap 95%} (n), and over replicates the range of the per-seed rates."""
    text = f"{s['rate']:.1f} [{s['ci95'][0]:.0f}, {s['ci95'][1]:.0f}] {{{s['boot95'][0]:.0f}, {s['boot95'][1]:.0f}}}"
    text += f" (n={s['n']})"
    if "seed_rates" in s:
        text += f" seeds {min(s['seed_rates']):.0f}-{max(s['seed_rates']):.0f}"
    return text


def _columns(summaries: list[dict], tasks: tuple[str, ...]) -> list[tuple[str, str | None]]:
    """Each task's column, then one per category where a task's cells span several (``summaries``:
    ``{task: summary}`` of each row)."""
    columns: list[tuple[str, str | None]] = []
    for t in tasks:
        columns.append((t, None))
        categories = dict.fromkeys(k for per_task in summaries for k in per_task[t].get("categories", {}))
        columns += [(t, k) for k in categories]
    return columns


def _header(columns: list[tuple[str, str | None]]) -> str:
    return " | ".join(t if k is None else f"{t}: {k}" for t, k in columns)


def _cells(per_task: dict, columns: list[tuple[str, str | None]]) -> str:
    def one(t: str, k: str | None) -> str:
        s = per_task[t] if k is None else per_task[t].get("categories", {}).get(k)
        return "-" if s is None else _fmt(s)

    return " | ".join(one(t, k) for t, k in columns)


def _interval_note(pooled: bool) -> str:
    return (
        "Success rate % of all episodes, [Wilson 95% interval over episodes], {hierarchical bootstrap 95% "
        f"interval: {'seeds, then ' if pooled else ''}objects within a seed, then episodes within an object, "
        f"{BOOTSTRAP.resamples} resamples, seed {BOOTSTRAP.seed}}} (n episodes). The bootstrap interval is the "
        "one that speaks for other objects" + (" and seeds" if pooled else "") + "; the goals use it. "
    )


def _exploration(adapt) -> str:
    return f"softmax, temperature {adapt.temperature}" if adapt.exploration == "softmax" else f"epsilon {adapt.epsilon}"


def markdown(
    s: dict,
    exp,
    checks: dict,
    paired: list[dict],
    steps: dict,
    per_seed_paired: dict | None = None,
    networks: list[dict] | None = None,
    instances: dict | None = None,
) -> str:
    c = exp.config
    pooled = (
        (
            f"Pooled over seeds {', '.join(map(str, c.seeds))} (each seed drives collection, training, adaptation and "
            "the evaluation episodes); 'seeds a-b' is the range of the per-seed rates. "
        )
        if c.seeds
        else ""
    )
    lines = [
        f"# Experiment `{c.name}`",
        "",
        pooled
        + f"Simulation harness {run_harness(exp.dir)} (`sim_harness.HARNESS_VERSION`). "
        + _interval_note(bool(c.seeds))
        + f"Adaptation budget {c.adapt.budget} interactions per task (shared by its novel categories), exploration {_exploration(c.adapt)} "
        f"over the top {c.adapt.top_k} of {c.adapt.k_candidates} distinct mapped pairs x {1 + c.adapt.perturbations} "
        f"x {c.adapt.orientations} orientations.",
        "",
    ]
    if s["table1"]:
        columns = _columns(list(s["table1"].values()), c.tasks)
        lines += [
            "## Table I: unseen instances of novel categories",
            "",
            "Ours is the paper's method: contacts mapped from the supporting set, networks fine-tuned on the "
            f"{c.adapt.budget} interactions (`{OURS_WO_AS_ROW.key}`). Ours + added sources also maps from the loop's "
            f"successful contacts (`{OURS_ROW.key}`, our extension). DualAfford fine-tuned spends the same interactions "
            f"on DualAfford's networks (`{OURS_WO_AT_ROW.key}`).",
            "",
            "| Method | " + _header(columns) + " |",
            "|---" * (len(columns) + 1) + "|",
        ]
        methods = [m for m in s["table1"] if m not in TABLE1_ORACLES]
        lines += [f"| {LABELS[m]} | " + _cells(s["table1"][m], columns) + " |" for m in methods]
        for m, rates in PAPER_TABLE1.items():
            paper = dict(zip(PAPER_TASK_ORDER, rates, strict=True))
            lines.append(
                f"| {LABELS[m]} (paper) | "
                + " | ".join(f"{paper[t]:.2f}" if k is None else "" for t, k in columns)
                + " |"
            )
        oracles = [m for m in s["table1"] if m in TABLE1_ORACLES]
        if oracles:
            lines.append("| *oracles: simulator knowledge a robot lacks* |" + " |" * len(columns))
            lines += [f"| {LABELS[m]} | " + _cells(s["table1"][m], columns) + " |" for m in oracles]
        lines.append("")
        versus = against_paper(s, c.tasks)
        if versus:
            lines += [
                "Against the paper's Table I: ours - paper in points, and the exact binomial p of our successes "
                "if the paper's rate were the truth (the paper gives no n); * where the paper's rate lies outside "
                "our bootstrap interval.",
                "",
                "| Method | " + " | ".join(c.tasks) + " |",
                "|---" * (len(c.tasks) + 1) + "|",
            ]
            for m in dict.fromkeys(r["method"] for r in versus):
                rows = {r["task"]: r for r in versus if r["method"] == m}
                lines.append(
                    f"| {LABELS[m]} | "
                    + " | ".join(
                        f"{rows[t]['difference']:+.1f} (p = {rows[t]['p']:.2g}){'*' if rows[t]['outside_boot95'] else ''}"
                        for t in c.tasks
                    )
                    + " |"
                )
            lines.append("")
    if instances:
        lines += ["## Table I per object", "", "Successes / episodes of each Table I cell on each of its objects.", ""]
        for t, per_method in instances.items():
            objects = sorted({i for counts in per_method.values() for i in counts})
            lines += [f"**{t}**", "", "| Method | " + " | ".join(objects) + " |", "|---" * (len(objects) + 1) + "|"]
            lines += [
                f"| {LABELS[m]} | "
                + " | ".join("{}/{}".format(*counts[i]) if i in counts else "-" for i in objects)
                + " |"
                for m, counts in per_method.items()
            ]
            lines.append("")
    if s["table2"]:
        columns = _columns([per_split[split] for per_split in s["table2"].values() for split in TABLE2_SPLITS], c.tasks)
        lines += [
            "## Table II: ablations",
            "",
            "Train: the base model, contacts mapped from the supporting set, on held-out instances of training categories "
            f"(one number per task, shared by the rows as in the paper). Ours is the paper's method (`{OURS_WO_AS_ROW.key}`), "
            "as in Table I.",
            "",
            "| Method | split | " + _header(columns) + " |",
            "|---" * (len(columns) + 2) + "|",
        ]
        for v, per_split in s["table2"].items():
            for split in TABLE2_SPLITS:
                lines.append(f"| {LABELS[v]} | {split} | " + _cells(per_split[split], columns) + " |")
        lines.append("")
    if s["efficiency"]:
        lines += [
            "## Efficiency: unseen novel instances against the interaction budget",
            "",
            "Success %, and in brackets the dual-check relabels (% of episodes): pairs whose two hands succeeded "
            "but that one hand alone also completes, counted as failures.",
            "",
            "| Method | task | n | " + " | ".join(f"b={b}" for b in c.budgets) + " |",
            "|---" * (len(c.budgets) + 3) + "|",
        ]
        for m, per_task in s["efficiency"].items():
            for t, points in per_task.items():
                lines.append(
                    f"| {LABELS[m]} | {t} | {points[0]['n']} | "
                    + " | ".join(f"{p['rate']:.1f} (+{100 * p['relabelled'] / p['n']:.0f})" for p in points)
                    + " |"
                )
        lines.append("")
    if steps:
        lines += [
            f"{OURS_ROW.label}: its curve, paired on its own episodes: each budget against the one before, "
            "A - B (p) {bootstrap 95%}, "
            f"and b={c.budgets[-1]} against b={c.budgets[0]}.",
            "",
            "| task | "
            + " | ".join(f"{k['from']}->{k['to']}" for k in next(iter(steps.values()))["steps"])
            + f" | {c.budgets[0]}->{c.budgets[-1]} |",
            "|---" * (len(c.budgets) + 1) + "|",
        ]
        for t, per in steps.items():
            lines.append(
                f"| {t} | "
                + " | ".join(
                    f"{k['difference']:+.1f} ({k['p']:.2g}) {{{k['boot95'][0]:+.0f}, {k['boot95'][1]:+.0f}}}"
                    for k in per["steps"] + [per["overall"]]
                )
                + " |"
            )
        lines += [
            "",
            f"What the episodes of {OURS_ROW.label} ended in at each budget (counts; valid failures: dragged, tilted, or short of the "
            "joint change; relabelled: one hand alone also succeeded; the rest are invalid trials' reasons):",
            "",
            "| task | outcome | " + " | ".join(f"b={b}" for b in c.budgets) + " |",
            "|---" * (len(c.budgets) + 2) + "|",
        ]
        for t, points in s["efficiency"][OURS_ROW.key].items():
            seen = {k for p in points for k in p["outcomes"]}
            for k in [k for k in OUTCOME_ORDER if k in seen] + sorted(seen - set(OUTCOME_ORDER)):
                lines.append(f"| {t} | {k} | " + " | ".join(str(p["outcomes"].get(k, 0)) for p in points) + " |")
        lines.append("")
    if paired:
        per_seed_paired = per_seed_paired or {}
        lines += [
            "## Paired comparisons",
            "",
            "A and B ran the same seeded episodes: wins = A succeeded where B failed, losses = the reverse; "
            "p = exact two-sided McNemar test on those discordant episodes"
            + (
                " (pooled: the discordant episodes of every seed together; per seed: A - B and p of each seed)."
                if per_seed_paired
                else "."
            ),
            "",
            "The bootstrap interval resamples the pairs hierarchically (seeds, objects, episodes); A and B are "
            "apart where it excludes 0.",
            "",
            "| A | B | split | task | A - B (points) | bootstrap 95% | wins / losses | p |"
            + (" per seed: A - B (p) |" if per_seed_paired else ""),
            "|---|---|---|---|---|---|---|---|" + ("---|" if per_seed_paired else ""),
        ]
        for k, r in enumerate(paired):
            line = (
                f"| {LABELS[r['a']]} | {LABELS[r['b']]} | {r['split']} | {r['task']} | {r['difference']:+.1f} | "
                f"[{r['boot95'][0]:+.1f}, {r['boot95'][1]:+.1f}] | {r['wins']} / {r['losses']} | {r['p']:.3g} |"
            )
            if per_seed_paired:
                line += (
                    " "
                    + ", ".join(
                        f"{rows[k]['difference']:+.0f} ({rows[k]['p']:.2g})" for rows in per_seed_paired.values()
                    )
                    + " |"
                )
            lines.append(line)
        lines.append("")
    if networks:
        lines += [
            "## Networks: ranking on held-out training instances",
            "",
            "ROC AUC of each trained network's scores against the outcomes of the executed trials on held-out "
            "instances of the training categories (0.5: no ranking; `meta.json` of each checkpoint). "
            + "; ".join(f"`{m}`: {users}" for m, users in NETWORK_USERS.items())
            + ".",
            "",
            "| model | task | seed | " + " | ".join(NETWORK_METRICS) + " |",
            "|---" * (len(NETWORK_METRICS) + 3) + "|",
        ]
        lines += [
            f"| {r['model']} | {r['task']} | {r['seed']} | "
            + " | ".join("-" if r[k] is None else f"{r[k]:.3f}" for k in NETWORK_METRICS)
            + " |"
            for r in sorted(networks, key=lambda r: (r["model"], PAPER_TASK_ORDER.index(r["task"]), r["seed"]))
        ]
        lines.append("")
    if checks:
        lines += (
            ["## Goals", "", "Each on the bootstrap interval of a paired difference (yes: it lies above 0).", ""]
            + [
                f"- {goal}: " + ", ".join(f"{t} {'yes' if ok else 'no'}" for t, ok in per.items())
                for goal, per in checks.items()
            ]
            + [""]
        )
    return "\n".join(lines)
