"""Could a robot have seen, before acting, that a loop's interaction would be invalid?

Each of the adaptation loops' interactions in the given run folders (``adapt/<loops>/<task>/``:
``interactions.jsonl`` and the observed cloud of each, ``points/<index>.npz``) is put through
the client's two robot-side checks (``client.feasibility.FeasibilityCheck``: observed points in
a hand's early approach; the two hands' boxes overlapping), which need only the cloud and the
hands' own geometry and motion.

It compares each check with the reason the simulator gave and writes, under ``--out``,
``clearance.json`` (config, per-interaction verdicts) and ``table.md`` (per task: how many
invalid trials each check flags, and how many valid ones, successes among them, it would have
thrown away).  No simulation runs; the outcomes are the logged ones.

Usage: PYTHONPATH=. python results/approach-clearance/clearance.py runs/paper-cpu-h4/seed-{0,1,2}
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import typer

from biadapt.tasks import TASK_NAMES
from client.feasibility import FeasibilityCheck


def verdicts(loop: Path, task: str, check: FeasibilityCheck) -> list[dict]:
    rows = []
    for line in (loop / "interactions.jsonl").read_text().splitlines():
        r = json.loads(line)
        with np.load(loop / "points" / f"{r['index']}.npz", allow_pickle=False) as z:
            cloud = z["points"]
        hands = [(np.array(r[f"p{i}"]), np.array(r[f"R{i}"])) for i in (1, 2)]
        rows.append(
            {
                "task": task,
                "loop": str(loop),
                "index": r["index"],
                "success": r["success"],
                "reason": None if r["valid"] else r["invalid_reason"],
                "cloud_points": [check.cloud_in_approach(cloud, point, rotation) for point, rotation in hands],
                "hands_overlap": check.hands_overlap(hands, task),
            }
        )
    return rows


def _by_cloud(r: dict) -> bool:
    return max(r["cloud_points"]) > 0


def _by_overlap(r: dict) -> bool:
    return r["hands_overlap"]


def _by_either(r: dict) -> bool:
    return _by_cloud(r) or _by_overlap(r)


def _flagged(subset: list[dict], flag) -> str:
    return f"{sum(map(flag, subset))}/{len(subset)}"


def _dropped(valid: list[dict], flag) -> str:
    hits = [r for r in valid if flag(r)]
    return f"{len(hits)} ({sum(r['success'] for r in hits)})"


def table(rows: list[dict]) -> str:
    """Per task: the invalid trials each check flags, and the valid ones (successes) it would drop."""
    lines = [
        "| task | trials | valid (successes) | early_contact flagged by cloud | hands_collide flagged by overlap "
        "| other invalid flagged by either | valid flagged by cloud (successes) | valid flagged by overlap (successes) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for task in [t for t in TASK_NAMES if any(r["task"] == t for r in rows)] + ["all"]:
        mine = [r for r in rows if task in ("all", r["task"])]
        valid = [r for r in mine if r["reason"] is None]
        early = [r for r in mine if r["reason"] == "early_contact"]
        collide = [r for r in mine if r["reason"] == "hands_collide"]
        other = [r for r in mine if r["reason"] not in (None, "early_contact", "hands_collide")]
        lines.append(
            f"| {task} | {len(mine)} | {len(valid)} ({sum(r['success'] for r in valid)}) "
            f"| {_flagged(early, _by_cloud)} | {_flagged(collide, _by_overlap)} | {_flagged(other, _by_either)} "
            f"| {_dropped(valid, _by_cloud)} | {_dropped(valid, _by_overlap)} |"
        )
    return "\n".join(lines) + "\n"


def main(
    runs: list[Path] = typer.Argument(..., help="run folders (runs/<name>/seed-N) whose loops to check"),
    out: Path = typer.Option(Path(__file__).parent, help="folder for clearance.json and table.md"),
    margin: float = typer.Option(
        0.003, help="metres the hand boxes are grown by for the cloud check (FeasibilityCheck.margin)"
    ),
    loops: str = typer.Option("mapped", help="which loops: the folder under adapt/ (mapped, affordance)"),
) -> None:
    """Check the logged loop interactions of RUNS with the two robot-side checks; write the verdicts and a table."""
    check = FeasibilityCheck(margin=margin)
    rows = []
    for run in runs:
        for task in TASK_NAMES:
            loop = run / "adapt" / loops / task
            if (loop / "interactions.jsonl").is_file():
                rows += verdicts(loop, task, check)
    if not rows:
        raise typer.BadParameter(f"no adapt/{loops}/<task>/interactions.jsonl under {', '.join(map(str, runs))}")
    out.mkdir(parents=True, exist_ok=True)
    settings = {
        "runs": [str(r) for r in runs],
        "margin": margin,
        "loops": loops,
        "approach": dataclasses.asdict(check.approach),
    }
    (out / "clearance.json").write_text(json.dumps({"config": settings, "rows": rows}, indent=1))
    (out / "table.md").write_text(table(rows))
    typer.echo(table(rows))


if __name__ == "__main__":
    typer.run(main)
