"""What Table I's episodes ended in, pooled over the committed seeds: the measured reason
behind each cell, and behind each gap to the paper's numbers (README, "Against the paper").

For every Table I row and task, the share of the novel-unseen episodes that succeeded, failed
valid (``experiments.report.outcome_class``: the joint short, the object dragged or tipped, a
two-hand success one hand alone achieves) or were invalid (the guard's reason: a hand touching
before its contact, the hands colliding, the palm, a penetration), per category where the task
has several.  Reads ``<seed>/episodes/*.jsonl(.gz)`` and ``<seed>/config.json``; runs nothing.
Writes ``outcomes.json`` and ``outcomes.md`` beside this file.

Usage: PYTHONPATH=. python results/paper-cpu-h4/outcomes.py results/paper-cpu-h4/seed-*
"""

from __future__ import annotations

import collections
import json
from pathlib import Path

import typer

from experiments.cells import table1_cell, table1_rows
from experiments.config import load_run_config
from experiments.report import LABELS, OUTCOME_ORDER, outcome_class
from sim_harness.assets.instances import category_of
from sim_harness.jsonl import read_json_lines

HERE = Path(__file__).parent
ALL = "all"


def seed_rows(seed_dir: Path, row: str, task: str, budget: int) -> list[dict]:
    """A Table I cell's episodes in a committed seed (``.jsonl.gz``) or a live run (``.jsonl``)."""
    path = seed_dir / "episodes" / f"{table1_cell(row, task, budget).key}.jsonl"
    rows = read_json_lines(path)
    if not rows:
        raise FileNotFoundError(f"{path} (or .gz) holds no episodes: is {seed_dir} a finished seed?")
    return rows


def tally(seed_dirs: list[Path]) -> dict:
    """``{task: {row: {category or "all": {outcome: count}}}}`` over the seeds' episodes."""
    config, _ = load_run_config(seed_dirs[0])
    out: dict = {}
    for task in config.tasks:
        for row in table1_rows(config.table1, config.adapt.add_sources):
            counts: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
            for seed_dir in seed_dirs:
                for episode in seed_rows(seed_dir, row, task, config.adapt.budget):
                    ending = outcome_class(episode)
                    counts[ALL][ending] += 1
                    counts[category_of(episode["instance_id"])][ending] += 1
            if len(counts) == 2:  # one category: its column is the pooled one
                counts = {ALL: counts[ALL]}
            out.setdefault(task, {})[row] = {k: dict(v) for k, v in counts.items()}
    return out


def _order(endings: set[str]) -> list[str]:
    valid = [e for e in OUTCOME_ORDER if e in endings]
    return valid + sorted(endings - set(valid))


def markdown(table: dict, seeds: list[str]) -> str:
    lines = [
        f"# What Table I's novel-unseen episodes ended in ({', '.join(seeds)})",
        "",
        "% of each cell's episodes; success, then the valid failures (relabelled: one hand alone "
        "also succeeds; dragged; tilted; short: the joint moved too little), then the invalid "
        "trials by the guard's reason. Written by `outcomes.py`.",
    ]
    for task, rows in table.items():
        endings = _order({e for cats in rows.values() for c in cats.values() for e in c})
        lines += ["", f"**{task}**", "", "| Row | category | n | " + " | ".join(endings) + " |"]
        lines.append("|---|---|---|" + "---|" * len(endings))
        for row, cats in rows.items():
            for category, counts in cats.items():
                n = sum(counts.values())
                shares = " | ".join(f"{100 * counts.get(e, 0) / n:.0f}" for e in endings)
                lines.append(f"| {LABELS[row]} | {category} | {n} | {shares} |")
    return "\n".join(lines) + "\n"


def main(seed_dirs: list[Path] = typer.Argument(..., help="committed seed folders (`seed-0` ...)")) -> None:
    """Tally Table I's endings over the seed folders; write outcomes.json and outcomes.md."""
    table = tally(sorted(seed_dirs))
    names = [d.name for d in sorted(seed_dirs)]
    (HERE / "outcomes.json").write_text(json.dumps({"seeds": names, "outcomes": table}, indent=1) + "\n")
    (HERE / "outcomes.md").write_text(markdown(table, names))
    typer.echo(f"wrote {HERE / 'outcomes.md'}")


if __name__ == "__main__":
    typer.run(main)
