"""`/map`'s mapper before and after the feature window (only the cells under the target's
object box are compared and upsampled), on a run's real supporting sets.

Each task's support images are mapped as targets onto the next task's supporting set (a
novel category, as in evaluation), with the evaluation's settings (k 8, one perturbation),
in fresh interpreters on one torch thread, alternating before / after, so both see the same
load. Writes every call's CPU seconds, a digest of its answer, and whether before and after
agree.

    git worktree add /tmp/before <commit before the window>
    .venv/bin/python results/performance/map-window/measure.py \\
        --support runs/paper-cpu-h4/seed-4/support --before /tmp/before --rounds 2 --per-task 8
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

TASKS = ("unfolding", "opening", "uncapping", "closing", "capping")

# Runs in the checkout given by PYTHONPATH: the same script maps with either code.
MAP = """
import json, sys, time
import numpy as np, torch
from biadapt.observation import Observation, backproject
from models.correspondence import mapping
from models.correspondence.backbone import get_backbone
from models.correspondence.supporting_set import SupportingSet
torch.set_num_threads(1)
root, per_task, tasks = sys.argv[1], int(sys.argv[2]), sys.argv[3].split(",")
backbone = get_backbone("geometric")
rows, seconds = [], []
for target_task, set_task in zip(tasks, tasks[1:] + tasks[:1]):
    sources = SupportingSet.load(f"{root}/{set_task}")
    sources.features(backbone)
    with np.load(f"{root}/{target_task}/images.npz") as z:
        images = {k: z[k] for k in z.files}
    for i in np.linspace(0, len(images["mask"]) - 1, per_task).astype(int):
        mask, depth, K = images["mask"][i] > 0, images["depth"][i], images["intrinsics"][i]
        vv, uu = np.nonzero(mask & (depth > 0))
        eye = np.eye(4, dtype=np.float32)
        points = backproject(np.stack([uu, vv], 1), depth, K, eye).astype(np.float32)
        target = Observation(images["rgb"][i], depth, K, eye, mask, points)
        described = mapping.describe_target(backbone, target)
        start = time.process_time()
        pairs = mapping.map_contacts(
            backbone, target, sources, task=set_task, k=8, perturbations=1, seed=int(i), described=described
        )
        seconds.append(time.process_time() - start)
        rows.append([p.to_json() for p in pairs])
print(json.dumps({"rows": rows, "seconds": seconds}))
"""


def run_once(code_root: Path, support: Path, per_task: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(code_root)}  # and cwd: `python -c` puts the cwd first on sys.path
    load = os.getloadavg()[0]
    done = subprocess.run(
        [sys.executable, "-c", MAP, str(support.resolve()), str(per_task), ",".join(TASKS)],
        env=env,
        cwd=code_root,
        capture_output=True,
        text=True,
        check=True,
    )
    result = json.loads(done.stdout.strip().splitlines()[-1])
    return {"load_1min_before": load, "time": time.time(), "seconds": result["seconds"], "pairs": pair_digests(result)}


def pair_digests(result: dict) -> list[str]:
    """One SHA-256 per /map of its whole answer (every pair's pixels, points, similarities),
    so that two runs compare answer by answer without storing them."""
    return [hashlib.sha256(json.dumps(row, sort_keys=True).encode()).hexdigest() for row in result["rows"]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--support", type=Path, required=True, help="a run's support/ folder (one folder per task)")
    parser.add_argument("--before", type=Path, required=True, help="a checkout of the code before the window")
    parser.add_argument(
        "--after", type=Path, default=Path(__file__).resolve().parents[3], help="default: this checkout"
    )
    parser.add_argument("--rounds", type=int, default=2, help="before/after pairs, alternating their order")
    parser.add_argument("--per-task", type=int, default=8, help="target images per task")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "runs.json")
    args = parser.parse_args()
    runs = []
    for r in range(args.rounds):
        for label in ("before", "after") if r % 2 == 0 else ("after", "before"):
            run = run_once(args.before if label == "before" else args.after, args.support, args.per_task)
            runs.append({"code": label, **run})
            print(
                f"{label:6s} median {statistics.median(run['seconds']):.3f} CPU s per /map  load {run['load_1min_before']:.2f}",
                flush=True,
            )
    before = [r for r in runs if r["code"] == "before"]
    after = [r for r in runs if r["code"] == "after"]
    same = [a == b for x, y in zip(before, after, strict=True) for a, b in zip(x["pairs"], y["pairs"], strict=True)]
    summary = {
        label: {
            "median_cpu_s_per_map": statistics.median(s for r in group for s in r["seconds"]),
            "maps": sum(len(r["seconds"]) for r in group),
        }
        for label, group in (("before", before), ("after", after))
    }
    summary["identical_pairs"] = f"{sum(same)} of {len(same)} maps"
    summary["speedup"] = summary["before"]["median_cpu_s_per_map"] / summary["after"]["median_cpu_s_per_map"]
    args.out.write_text(json.dumps({"summary": summary, "runs": runs}, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
