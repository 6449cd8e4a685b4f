"""Two run folders of one experiment, cell by cell: what moved, and whether it is more than noise.

When the harness or the code changes, the same config and seeds re-run the same seeded
episodes (same instance, same episode seed, index by index), so the two runs' outcomes can be
paired like two methods: ``compare_runs`` matches every cell both runs planned, checks that
its episodes are the same ones, and gives each run's rate with its Wilson interval and per-seed
rates, the exact McNemar test on the episodes where exactly one run succeeded, and what
each run's episodes ended in (``report.outcome_class``), which is what says why a cell moved.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from experiments.cells import TABLE1_ORACLES, planned_cells, table1_cell
from experiments.config import load_run_config, run_harness
from experiments.pipeline import Experiment
from experiments.replicates import seed_config
from experiments.report import (
    LABELS,
    OUTCOME_ORDER,
    cell_summary,
    interval_error,
    outcome_counts,
    paired_test,
    save_figure,
)


def seed_runs(run_dir: Path) -> dict[int, Experiment]:
    """A run folder's per-seed runs (one, for a config without ``seeds``)."""
    config, _ = load_run_config(run_dir)
    if not config.seeds:
        return {config.seed: Experiment(config, run_dir)}
    return {s: Experiment(seed_config(config, s), run_dir / f"seed-{s}") for s in config.seeds}


def _aligned(before: list[dict], after: list[dict], where: str) -> None:
    if len(before) != len(after):
        raise ValueError(
            f"{where}: {len(before)} episodes in one run and {len(after)} in the other; "
            "only runs of the same episodes pair"
        )
    for x, y in zip(before, after, strict=True):
        if (x["index"], x["instance_id"], x["seed"]) != (y["index"], y["instance_id"], y["seed"]):
            raise ValueError(
                f"{where}: episode {x['index']} is {x['instance_id']} (seed {x['seed']}) in one run and "
                f"{y['instance_id']} (seed {y['seed']}) in the other; only runs of the same episodes pair"
            )


def compare_runs(before_dir: Path, after_dir: Path, seeds: list[int] | None = None) -> dict:
    """Every cell both runs planned, over ``seeds`` (default: those both ran), first n episodes
    of each seed where n is the smaller of the two runs' counts."""
    before_dir, after_dir = Path(before_dir), Path(after_dir)
    runs = {"before": seed_runs(before_dir), "after": seed_runs(after_dir)}
    common = sorted(set(runs["before"]) & set(runs["after"]))
    seeds = common if seeds is None else seeds
    missing = [s for s in seeds if s not in common]
    if not seeds or missing:
        raise ValueError(f"seeds {missing or seeds} are not in both runs (both ran {common})")
    plans = {label: planned_cells(next(iter(r.values())).config) for label, r in runs.items()}
    after_n = {cell.key: n for cell, n in plans["after"].items()}
    cells = {}
    for cell, n_before in plans["before"].items():
        if cell.key not in after_n:
            continue
        n = min(n_before, after_n[cell.key])
        rows = {label: {s: r[s].cell_results(cell, n) for s in seeds} for label, r in runs.items()}
        for s in seeds:
            _aligned(rows["before"][s], rows["after"][s], f"cell {cell.key}, seed {s}")
        pooled = {label: [row for s in seeds for row in per_seed[s]] for label, per_seed in rows.items()}
        entry: dict[str, Any] = {
            label: cell_summary(pooled[label])
            | {
                "seed_rates": [cell_summary(rows[label][s])["rate"] for s in seeds],
                "outcomes": outcome_counts(pooled[label]),
            }
            for label in rows
        }
        entry["paired"] = paired_test(pooled["after"], pooled["before"])  # after - before
        cells[cell.key] = entry
    config = next(iter(runs["before"].values())).config
    return {
        "before": {"dir": str(before_dir), "harness": run_harness(before_dir)},
        "after": {"dir": str(after_dir), "harness": run_harness(after_dir)},
        "seeds": seeds,
        "cells": cells,
        "table1": _table1_keys(config, cells),
    }


def _table1_keys(config, cells: dict) -> dict[str, dict[str, str]]:
    """method -> task -> cell key, for the Table I rows both runs have."""
    keys = {}
    for method in config.table1:
        per_task = {t: table1_cell(method, t, config.adapt.budget).key for t in config.tasks}
        if all(k in cells for k in per_task.values()):
            keys[method] = per_task
    return keys


def _outcome_change(cell: dict, outcome: str) -> str:
    before, after = (cell[label]["outcomes"].get(outcome, 0) for label in ("before", "after"))
    return f"{before} -> {after}" if before != after else str(before)


def _invalid_change(cell: dict) -> str:
    """Invalid trials before -> after, by reason (those that changed)."""
    reasons = sorted((set(cell["before"]["outcomes"]) | set(cell["after"]["outcomes"])) - set(OUTCOME_ORDER))
    parts = [
        f"{r} {_outcome_change(cell, r)}"
        for r in reasons
        if cell["before"]["outcomes"].get(r, 0) != cell["after"]["outcomes"].get(r, 0)
    ]
    return ", ".join(parts) or "-"


def markdown(comparison: dict) -> str:
    b, a, keys = comparison["before"], comparison["after"], comparison["table1"]
    tasks = list(next(iter(keys.values()))) if keys else []
    lines = [
        f"# `{a['dir']}` (harness {a['harness']}) against `{b['dir']}` (harness {b['harness']})",
        "",
        f"Seeds {', '.join(map(str, comparison['seeds']))}, pooled. Each cell: before -> after (success %), "
        "after - before in points, and the exact McNemar p on the same seeded episodes "
        "(wins: after succeeded where before failed). Per-seed rates and Wilson intervals are in `compare.json`.",
        "",
    ]
    if keys:
        lines += [
            "## Table I, unseen instances of novel categories",
            "",
            "| Method | " + " | ".join(tasks) + " |",
            "|---" * (len(tasks) + 1) + "|",
        ]
        methods = [m for m in keys if m not in TABLE1_ORACLES] + [m for m in keys if m in TABLE1_ORACLES]
        for m in methods:
            row = []
            for t in tasks:
                c = comparison["cells"][keys[m][t]]
                p = c["paired"]
                mark = "**" if p["p"] < 0.05 else ""
                row.append(
                    f"{c['before']['rate']:.0f} -> {c['after']['rate']:.0f} ({mark}{p['difference']:+.0f}{mark}, "
                    f"p = {p['p']:.2g}, n = {p['n']})"
                )
            lines.append(f"| {LABELS[m]} | " + " | ".join(row) + " |")
        lines += ["", "Bold: p < 0.05.", ""]
        lines += [
            "What the episodes ended in, before -> after (counts; valid failures: dragged past 5 cm, tilted past "
            "30 deg, or short of the joint change; relabelled: one hand alone also succeeded; the rest are invalid trials):",
            "",
            "| Method | task | " + " | ".join(OUTCOME_ORDER) + " | invalid |",
            "|---" * (len(OUTCOME_ORDER) + 3) + "|",
        ]
        for m in methods:
            for t in tasks:
                c = comparison["cells"][keys[m][t]]
                lines.append(
                    f"| {LABELS[m]} | {t} | "
                    + " | ".join(_outcome_change(c, k) for k in OUTCOME_ORDER)
                    + f" | {_invalid_change(c)} |"
                )
        lines.append("")
    moved = [(k, c) for k, c in comparison["cells"].items() if c["paired"]["p"] < 0.05]
    lines += [
        "## Every cell that moved (p < 0.05)",
        "",
        "| cell | before [95%] | after [95%] | after - before | wins / losses | p |",
        "|---|---|---|---|---|---|",
    ]
    for key, c in sorted(moved, key=lambda kc: kc[1]["paired"]["p"]):
        lo_b, hi_b = c["before"]["ci95"]
        lo_a, hi_a = c["after"]["ci95"]
        p = c["paired"]
        lines.append(
            f"| `{key}` | {c['before']['rate']:.1f} [{lo_b:.0f}, {hi_b:.0f}] | {c['after']['rate']:.1f} [{lo_a:.0f}, {hi_a:.0f}] | "
            f"{p['difference']:+.1f} | {p['wins']} / {p['losses']} | {p['p']:.2g} |"
        )
    lines += [
        "",
        f"{len(moved)} of {len(comparison['cells'])} cells moved at p < 0.05 "
        "(with this many cells, about 1 in 20 does so by chance).",
        "",
    ]
    return "\n".join(lines)


def figure(comparison: dict, path: Path) -> None:
    """Table I before and after, side by side per task, with Wilson intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = comparison["table1"]
    if not keys:
        return
    tasks = list(next(iter(keys.values())))
    fig, axes = plt.subplots(1, len(tasks), figsize=(3.0 * len(tasks), 3.4), squeeze=False, sharey=True)
    for ax, task in zip(axes[0], tasks, strict=True):
        for k, method in enumerate(keys):
            c = comparison["cells"][keys[method][task]]
            for label, dx, colour in (("before", -0.12, "#999999"), ("after", 0.12, "#4c72b0")):
                s = c[label]
                ax.errorbar(
                    k + dx,
                    s["rate"],
                    yerr=[[e] for e in interval_error(s)],
                    fmt="o",
                    color=colour,
                    capsize=2,
                    label=f"{label} (harness {comparison[label]['harness']})" if k == 0 else None,
                )
        ax.set_xticks(range(len(keys)), [LABELS[m] for m in keys], rotation=60, ha="right", fontsize=8)
        ax.set_title(task, fontsize=10)
        ax.set_ylim(0, 100)
    save_figure(fig, axes[0][0], "success %, unseen novel instances", path)


def write_comparison(comparison: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "compare.json").write_text(json.dumps(comparison, indent=1))
    (out / "compare.md").write_text(markdown(comparison))
    figure(comparison, out / "compare.png")
