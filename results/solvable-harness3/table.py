"""The clear share per task and split from `biadapt check solvable --out` files, as markdown.

    python results/solvable-harness3/table.py results/solvable-harness3/raw/*.jsonl > results/solvable-harness3/table.md

Cells with several files (seeds) are pooled; each cell gives clear / n with the Wilson 95%
interval, and the blocked states by their first blocker (the earliest phase; hands together
counted as "hands").
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from biadapt.stats import wilson_interval
from sim_harness.jsonl import read_json_lines
from sim_harness.solvable import PHASES


def first_cause(blocked: list[dict]) -> str:
    first = min(
        blocked, key=lambda b: (PHASES.index(b["phase"]), b["hand"] == "1+2", b["step"], b["hand_link"] != "palm")
    )
    who = (
        "hands"
        if first["hand"] == "1+2"
        else f"hand {first['hand']} {first['hand_link']} on {first['link'] or 'nothing'}"
    )
    return f"{who}, {first['phase']}"


def main(paths: list[str]) -> None:
    cells: dict[tuple[str, str, str], list[dict]] = {}
    for path in paths:
        objects = "real" if Path(path).name.startswith("real") else "procedural"
        for row in read_json_lines(path):
            kind = "real" if objects == "real" and row["instance_id"].startswith("partnet:") else "procedural"
            if objects == "real" and kind == "procedural":
                continue  # the procedural cells of the real splits are measured with the procedural ones
            cells.setdefault((row["task"], row["split"], kind), []).append(row)
    print("| task | split | objects | clear / n | clear share (95% CI) | blocked states by first blocker |")
    print("|---|---|---|---|---|---|")
    for (task, split, kind), rows in sorted(cells.items()):
        clear = sum(r["clear"] for r in rows)
        lo, hi = wilson_interval(clear, len(rows))
        causes = Counter(first_cause(r["blocked"]) for r in rows if not r["clear"])
        text = "; ".join(f"{cause} {n}" for cause, n in causes.most_common()) or "-"
        print(
            f"| {task} | {split} | {kind} | {clear} / {len(rows)} | {clear / len(rows):.2f} ({lo:.2f}-{hi:.2f}) | {text} |"
        )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("paths", nargs="+", help="`biadapt check solvable --out` files (.jsonl or .jsonl.gz)")
    main(parser.parse_args().paths)
