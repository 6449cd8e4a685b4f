"""The tables of this folder's README from its raw files: how far each start state moves by
itself (``biadapt check solvable --out`` lines in raw/solvable/), and the scripted policies
with the harness's hinge and with a friction hinge (``hinge.py`` output in raw/hinge/), with
Wilson 95% intervals.

Usage: PYTHONPATH=. python results/at-rest/table.py > results/at-rest/table.md"""

import argparse
import gzip
import json
import re
from collections import defaultdict
from pathlib import Path

import numpy as np

from biadapt.stats import wilson_interval
from biadapt.tasks import get_task

RAW = Path(__file__).parent / "raw"
KINDS = ("procedural", "real")
SPLITS = ("train-test", "novel-seen", "novel-unseen")
TASKS = ("unfolding", "opening", "uncapping", "closing", "capping")
SUMMARY = re.compile(r"success (\d+)/(\d+) valid (\d+) at rest (\d+)")
REPLAYED = re.compile(
    r"seed-(\d+)/episodes/([\w.-]+?)\.(opening|closing)\.novel-unseen\.jsonl\.gz: logged (\d+), kept (\d+), lost (\d+), gained (\d+)"
)
ROWS = {
    "heuristic.none-b0": "*Heuristic (ground-truth part poses)*",
    "m-where2act.m2a-b0": "M-Where2Act",
    "dualafford.base-b0": "DualAfford",
    "dualafford.affordance-b50": "DualAfford fine-tuned (same 50)",
    "ours.mapped-weights-b50": "**Ours**",
    "ours.base-b0": "Ours w/o FA",
    "ours.mapped-b50": "Ours + added sources (extension)",
    "oracle.none-b0": "*Oracle: annotated grasps*",
}
EPISODES_PER_SEED = 100


def rest_table() -> list[str]:
    lines = [
        "| objects | task | split | at rest | joint moved by itself, rad (median / max) | with the task / against it | centre moved > 5 mm |",
        "|---|---|---|---|---|---|---|",
    ]
    for kind in KINDS:
        for split in SPLITS:
            rows = defaultdict(list)
            with gzip.open(RAW / "solvable" / f"{kind}-{split}.jsonl.gz", "rt") as f:
                for line in f:
                    row = json.loads(line)
                    rows[row["task"]].append(row)
            for task in TASKS:
                cell = rows[task]
                joint = np.array([r["moves_by_itself"]["joint"] for r in cell]) * get_task(task).direction
                rest = sum(r["at_rest"] for r in cell)
                shifted = sum(r["moves_by_itself"]["shift"] > 0.005 for r in cell)
                lines.append(
                    f"| {kind} | {task} | {split} | {rest}/{len(cell)} | {np.median(np.abs(joint)):.3f} / "
                    f"{np.abs(joint).max():.3f} | {int(np.sum(joint > 0.005))} / {int(np.sum(joint < -0.005))} | {shifted} |"
                )
    return lines


def _cell(kind: str, hinge: str, task: str, split: str, policy: str) -> str:
    last = (RAW / "hinge" / f"{kind}.{hinge}.{task}.{split}.{policy}.txt").read_text().strip().splitlines()[-1]
    successes, n, valid, rest = (int(g) for g in SUMMARY.search(last).groups())
    lo, hi = wilson_interval(successes, n)
    return f"{successes}/{n} ({100 * lo:.0f}-{100 * hi:.0f}%), {valid} valid, {rest} at rest"


def hinge_table() -> list[str]:
    lines = [
        "| objects | task | split | policy | viscous hinge (the harness) | friction hinge (B) |",
        "|---|---|---|---|---|---|",
    ]
    for kind in KINDS:
        for task in ("opening", "closing"):
            for split in ("train-test", "novel-seen"):
                for policy in ("oracle", "heuristic"):
                    lines.append(
                        f"| {kind} | {task} | {split} | {policy} | {_cell(kind, 'none', task, split, policy)} | "
                        f"{_cell(kind, 'B', task, split, policy)} |"
                    )
    return lines


def replay_table() -> list[str]:
    counts: dict = defaultdict(lambda: [0, 0, 0, 0])  # (row, task): logged, lost, gained, seeds
    for path in sorted((RAW / "replay").glob("seed-*.B.txt")):
        for line in path.read_text().splitlines():
            seed, row, task, logged, _, lost, gained = REPLAYED.search(line).groups()
            cell = counts[(row, task)]
            cell[0] += int(logged)
            cell[1] += int(lost)
            cell[2] += int(gained)
            cell[3] += 1
    lines = [
        "| row | opening: logged -> friction hinge (lost, gained) | closing: logged -> friction hinge (lost, gained) |",
        "|---|---|---|",
    ]
    for row, name in ROWS.items():
        cells = []
        for task in ("opening", "closing"):
            logged, lost, gained, seeds = counts[(row, task)]
            n = seeds * EPISODES_PER_SEED
            cells.append(f"{100 * logged / n:.1f} -> {100 * (logged - lost + gained) / n:.1f} (-{lost}, +{gained})")
        lines.append(f"| {name} | {cells[0]} | {cells[1]} |")
    return lines


parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.parse_args()
print("## Left alone\n")
print("\n".join(rest_table()))
print("\n## Scripted policies, viscous and friction hinges (same episodes)\n")
print("\n".join(hinge_table()))
print("\n## Table I's opening and closing episodes replayed with the friction hinge (seeds 0-4, n = 500 per cell)\n")
print("\n".join(replay_table()))
