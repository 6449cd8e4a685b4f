"""Join `biadapt check solvable` verdicts with a run's committed episode records.

    python results/solvable-harness3/join_episodes.py --run results/paper-cpu-yardstick \
        --verdicts 'results/solvable-harness3/raw/novel-unseen.seed-{seed}.jsonl' --split novel-unseen --seeds 0 1 2

Per task and cell (Table I's rows by default): how many start states are clear / blocked,
the successes on each (Wilson 95% intervals), and why trials in clear states failed. The
verdicts are made without outcomes; this script is the only place the two meet.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from biadapt.stats import rate_summary
from sim_harness.jsonl import read_json_lines

TABLE1_CELLS = ("oracle.none-b0", "heuristic.none-b0", "ours.mapped-b50", "dualafford.base-b0", "m-where2act.m2a-b0")


def episode_file(run: Path, seed: int, cell: str, task: str, split: str) -> Path:
    """A cell's episode log, stored plain or compressed."""
    plain = run / f"seed-{seed}" / "episodes" / f"{cell}.{task}.{split}.jsonl"
    compressed = plain.with_name(plain.name + ".gz")
    return compressed if compressed.exists() and not plain.exists() else plain


def join(run: Path, verdicts: str, split: str, seeds: list[int], cells: list[str]) -> dict:
    """{task: {cell: {episodes, blocked, unmatched, on_clear, on_blocked, clear_failures}}}."""
    grouped: dict = {}
    for seed in seeds:
        for verdict in read_json_lines(verdicts.format(seed=seed)):
            if verdict["split"] != split:
                continue
            for cell in cells:
                path = episode_file(run, seed, cell, verdict["task"], split)
                if not path.exists():
                    continue
                records = grouped.setdefault(
                    ("_records", seed, cell, verdict["task"]),
                    {(r["index"], r["seed"]): r for r in read_json_lines(path)},
                )
                slot = grouped.setdefault((verdict["task"], cell), {"clear": [], "blocked": [], "unmatched": 0})
                record = records.get((verdict["index"], verdict["seed"]))
                if record is None or record["instance_id"] != verdict["instance_id"]:
                    slot["unmatched"] += 1
                else:
                    slot["clear" if verdict["clear"] else "blocked"].append(record)
    report: dict = {}
    for key, slot in grouped.items():
        if key[0] == "_records":
            continue
        task, cell = key
        row = {
            "episodes": len(slot["clear"]) + len(slot["blocked"]),
            "blocked": len(slot["blocked"]),
            "unmatched": slot["unmatched"],
        }
        for kind in ("clear", "blocked"):
            records = slot[kind]
            row[f"on_{kind}"] = (
                rate_summary(sum(bool(r["success"]) for r in records), len(records)) if records else None
            )
        row["clear_failures"] = dict(
            Counter(r["invalid_reason"] or "valid, not a success" for r in slot["clear"] if not r["success"])
        )
        report.setdefault(task, {})[cell] = row
    return report


def _rate(rate: dict | None) -> str:
    return (
        "-"
        if rate is None
        else f"{rate['successes']}/{rate['episodes']} ({100 * rate['ci95'][0]:.0f}-{100 * rate['ci95'][1]:.0f}%)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="experiment run folder with seed-S/episodes/")
    parser.add_argument("--verdicts", required=True, help="verdict JSONL per seed, {seed} in the path")
    parser.add_argument("--split", default="novel-unseen")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--cells", nargs="+", default=list(TABLE1_CELLS), help="policy.model-bBUDGET of the episode files"
    )
    parser.add_argument("--json", action="store_true", help="print the joined table as JSON last")
    args = parser.parse_args()
    report = join(args.run, args.verdicts, args.split, args.seeds, args.cells)
    print("| task | cell | blocked / n | successes on blocked | successes on clear | failures on clear |")
    print("|---|---|---|---|---|---|")
    for task, cells in report.items():
        for cell, row in cells.items():
            failures = ", ".join(f"{reason} {n}" for reason, n in sorted(row["clear_failures"].items())) or "-"
            print(
                f"| {task} | {cell} | {row['blocked']} / {row['episodes']} | {_rate(row['on_blocked'])} | {_rate(row['on_clear'])} | "
                f"{failures}{'; unmatched ' + str(row['unmatched']) if row['unmatched'] else ''} |"
            )
    if args.json:
        print(json.dumps(report))


if __name__ == "__main__":
    main()
