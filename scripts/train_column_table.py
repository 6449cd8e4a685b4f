"""Markdown table of the Table II "Train" column from `biadapt eval --out` files.

python scripts/train_column_table.py results/train_column > results/train_column/table.md
"""

import json
from pathlib import Path

import typer

from sim_harness.methods import DUALAFFORD, M_WHERE2ACT, OURS

PAPER = {"unfolding": 75.50, "opening": 63.50, "uncapping": 43.22, "closing": 76.00, "capping": 75.00}
POLICIES = (OURS.name, DUALAFFORD.name, M_WHERE2ACT.name)  # biadapt eval --policy names


def main(
    folder: Path = typer.Argument(..., help="folder of <policy>-<task>.json files written by `biadapt eval --out`"),
) -> None:
    """Prints the markdown table; a (policy, task) without its file reads "not run"."""
    print("| task | paper (Train) | " + " | ".join(POLICIES) + " |")
    print("|---|---|" + "---|" * len(POLICIES))
    for task, paper in PAPER.items():
        cells = []
        for policy in POLICIES:
            path = folder / f"{policy}-{task}.json"
            if not path.exists():
                cells.append("not run")
                continue
            r = json.loads(path.read_text())[task]
            lo, hi = r["ci95"]
            cells.append(
                f"{100 * r['success_rate']:.1f} ({100 * lo:.1f}-{100 * hi:.1f}), n={r['episodes']}, {r['valid']} valid"
            )
        print(f"| {task} | {paper:.2f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    typer.run(main)
