"""The runs of ``run.sh``, side by side: the evaluation stage's wall time, the invocation's
wall and CPU seconds (server and workers included), the load, and whether every run's
episode records equal the first run's.

    python results/performance/map-memo/summarise.py WORK_DIR NAME [NAME ...] > runs.json
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

IDENTICAL = Path(__file__).resolve().parents[1] / "eval-cache" / "identical.py"


def run_figures(work: Path, name: str) -> dict:
    wall, user, sys_s = (float(x) for x in (work / f"{name}.time").read_text().split()[1::2])
    load = [
        float((work / f"{name}.load-{end}").read_text().split("load average:")[1].split(",")[0])
        for end in ("start", "end")
    ]
    stage = json.loads((work / name / "stages" / "evaluate.done").read_text())["seconds"]
    return {
        "run": name,
        "evaluate_stage_s": stage,
        "invocation_wall_s": wall,
        "cpu_s": user + sys_s,
        "load_1min_start_end": load,
    }


def identical(a: Path, b: Path) -> dict:
    out = subprocess.run([sys.executable, str(IDENTICAL), str(a), str(b)], capture_output=True, text=True, check=True)
    report = json.loads(out.stdout)
    return {k: report[k] for k in ("runs", "cells", "episodes", "identical", "differences")}


parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("work_dir", type=Path)
parser.add_argument("names", nargs="+")
args = parser.parse_args()
first = args.work_dir / args.names[0]
print(
    json.dumps(
        {
            "runs": [run_figures(args.work_dir, n) for n in args.names],
            "identical_to_first": [identical(first, args.work_dir / n) for n in args.names[1:]],
        },
        indent=1,
    )
)
