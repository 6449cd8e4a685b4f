"""Tables, figures and raw JSON of an experiment, from its episode logs (``<run>/results/``).

Every rate is a percentage of all episodes of its cell (an invalid trial is a failure),
with the Wilson 95% interval, the hierarchical bootstrap 95% interval (seeds, objects,
episodes: ``hierarchical_bootstrap``) and n beside it, and per category where a cell's
objects span several.  ``goals`` checks the paper's claims per task
(Ours above DualAfford, the ablation ordering, the adaptation's gain and a rising curve).
Two methods of one task and split run the same seeded episodes, so ``paired`` also compares
them episode by episode (exact McNemar test on the discordant episodes), which separates
methods that overlapping intervals cannot; ``against_paper`` tests Ours' and DualAfford's
cells against the paper's rates.  Every summary also counts its dual-check relabels (both
hands succeeded, but one hand alone did too), which is what moves the capping and uncapping
curves; each efficiency point also counts what its episodes ended in (``outcome_class``), which
is what says why a curve dips.

One job per module: ``statistics`` computes the summaries and tests, ``tables`` renders the
Markdown, ``figures`` draws the PNGs; ``write_results`` here writes them all.
"""

from __future__ import annotations

import json

from experiments.config import run_harness
from experiments.gallery import gallery_markdown
from experiments.report.figures import efficiency_figure, interval_error, save_figure, table1_figure
from experiments.report.statistics import (
    BOOTSTRAP,
    NETWORK_METRICS,
    OUTCOME_ORDER,
    PAIRED,
    BootstrapSettings,
    CellSummary,
    PairedTest,
    against_paper,
    attach_seed_rates,
    cell_summary,
    collect_summaries,
    efficiency_steps,
    goals,
    hierarchical_bootstrap,
    network_metrics,
    outcome_class,
    outcome_counts,
    paired_comparisons,
    paired_test,
    per_instance,
)
from experiments.report.tables import NETWORK_USERS, markdown
from experiments.rows import LABELS

__all__ = [
    "LABELS",
    "NETWORK_METRICS",
    "NETWORK_USERS",
    "OUTCOME_ORDER",
    "PAIRED",
    "BOOTSTRAP",
    "BootstrapSettings",
    "CellSummary",
    "PairedTest",
    "against_paper",
    "attach_seed_rates",
    "cell_summary",
    "collect_summaries",
    "efficiency_figure",
    "efficiency_steps",
    "goals",
    "hierarchical_bootstrap",
    "interval_error",
    "markdown",
    "network_metrics",
    "outcome_class",
    "outcome_counts",
    "paired_comparisons",
    "paired_test",
    "per_instance",
    "save_figure",
    "table1_figure",
    "write_results",
]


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
    table1 = {
        "table1": {m: {t: v["rate"] for t, v in per.items()} for m, per in s["table1"].items()},
        "n": {m: {t: v["n"] for t, v in per.items()} for m, per in s["table1"].items()},
        "boot95": {m: {t: v["boot95"] for t, v in per.items()} for m, per in s["table1"].items()},
        "labels": {m: LABELS[m] for m in s["table1"]},
        # a task whose novel objects span categories (closing: box and pliers), each one's summary
        "categories": {
            m: {t: v["categories"] for t, v in per.items() if "categories" in v} for m, per in s["table1"].items()
        },
    }
    (out / "table1.json").write_text(json.dumps(table1, indent=1))
    (out / "table2.json").write_text(json.dumps({"table2": s["table2"]}, indent=1))
    (out / "efficiency.json").write_text(
        json.dumps(
            {"budgets": list(exp.config.budgets), "efficiency": s["efficiency"], "ours_paired_steps": steps}, indent=1
        )
    )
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
    (out / "tables.md").write_text(
        markdown(s, exp, checks, paired, steps, per_seed_paired, networks, instances)
        + gallery_markdown(exp, out, instances)
    )
    figures = []
    if s["table1"]:
        table1_figure(s, exp, out / "table1.png")
        figures.append("table1.png")
    if s["efficiency"]:
        efficiency_figure(s, exp, out / "efficiency.png")
        figures.append("efficiency.png")
    return {"results": str(out), "figures": figures, **table1, "goals": checks}
