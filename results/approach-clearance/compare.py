"""A feasible-only evaluation against the same policy's committed cell, on the same episodes.

Each ``raw/<cell>.feasible.<task>.<split>.json`` (``biadapt eval --feasible-only --out``, same
checkpoint, split and episode seed as the run's cell) is paired with the same episodes executed
best-ranked: ``raw/<cell>.best-ranked.<task>.<split>.json`` where there is one, else the run's
``episodes/<cell>.<task>.<split>.jsonl.gz``: success rates, how each ended (success, failed,
or the guard's invalid reason), and the paired difference (wins, losses, McNemar p, and the
bootstrap interval over objects and episodes: one seed, so no seed level).  Writes
``compare.json`` and ``compare.md`` beside this file.

Usage: PYTHONPATH=. python results/approach-clearance/compare.py results/paper-cpu-h4/seed-0
"""

from __future__ import annotations

import collections
import json
from pathlib import Path

import typer

from biadapt.stats import wilson_interval
from biadapt.tasks import TASK_NAMES
from experiments.report.statistics import paired_test
from sim_harness.jsonl import read_json_lines

HERE = Path(__file__).parent


def ending(row: dict) -> str:
    if not row["valid"]:
        return row["invalid_reason"]
    return "success" if row["success"] else "failed"


def rate(rows: list[dict]) -> str:
    k, n = sum(bool(r["success"]) for r in rows), len(rows)
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:.0f} ({100 * lo:.0f}-{100 * hi:.0f})"


def endings(rows: list[dict]) -> str:
    return ", ".join(f"{k} {v}" for k, v in collections.Counter(map(ending, rows)).most_common())


def best_ranked_rows(log: Path, task: str) -> list[dict]:
    """The rows of a ``biadapt eval --out`` file or of a run's episode log."""
    if log.suffix == ".json":
        return json.loads(log.read_text())[task]["results"]
    return read_json_lines(log)


def main(
    run: Path = typer.Argument(..., help="the exported seed folder whose episodes/ holds the cells without the check"),
    raw: Path = typer.Option(HERE / "raw", help="folder of the feasible-only `biadapt eval --out` files"),
) -> None:
    """Pair each feasible-only evaluation in RAW with RUN's cell on the same episodes; write compare.json/.md."""
    cells, lines = (
        [],
        [
            "| cell | task | n | best-ranked % (95%) | feasible-only % (95%) | difference [bootstrap 95%] | wins / losses, p | best-ranked ended | feasible-only ended |",
            "|---|---|---|---|---|---|---|---|---|",
        ],
    )
    for path in sorted(
        raw.glob("*.feasible.*.json"), key=lambda p: (p.name.split(".")[0], TASK_NAMES.index(p.name.split(".")[-3]))
    ):
        cell, task, split = path.name.removesuffix(".json").replace(".feasible", "").rsplit(".", 2)
        after = json.loads(path.read_text())[task]["results"]
        log = path.with_name(path.name.replace(".feasible.", ".best-ranked."))
        if not log.is_file():
            log = run / "episodes" / f"{cell}.{task}.{split}.jsonl.gz"
        by_index = {r["index"]: r for r in best_ranked_rows(log, task)}
        before = [by_index[r["index"]] for r in after]
        test = paired_test(after, before)
        lo, hi = test["boot95"]
        cells.append({"cell": cell, "task": task, "split": split, "log": str(log), "paired": test})
        lines.append(
            f"| {cell} | {task} {split} | {test['n']} | {rate(before)} | {rate(after)} "
            f"| {test['difference']:+.0f} [{lo:+.0f}, {hi:+.0f}] | {test['wins']} / {test['losses']}, {test['p']:.2g} "
            f"| {endings(before)} | {endings(after)} |"
        )
    if not cells:
        raise typer.BadParameter(f"no *.feasible.*.json under {raw}")
    (HERE / "compare.json").write_text(json.dumps({"run": str(run), "cells": cells}, indent=1))
    (HERE / "compare.md").write_text("\n".join(lines) + "\n")
    typer.echo("\n".join(lines))


if __name__ == "__main__":
    typer.run(main)
