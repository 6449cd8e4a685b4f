"""`biadapt bench train` with OpenMP's default wait policy (idle threads spin) and with
PASSIVE (they sleep), interleaved in one run so both see the same load; writes the raw runs
and the medians.

    .venv/bin/python results/performance/openmp-wait/measure.py --pairs 4 --out results/performance/openmp-wait
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

# The bench's own function in a fresh interpreter: the policy must be set before torch loads,
# and the `biadapt` command would set PASSIVE itself when the variable is unset.
BENCH = """
import json, torch
from models.bench import bench_train
from models.networks import PerceptionConfig
from models.training import TrainConfig
torch.set_num_threads({threads})
print(json.dumps(bench_train(PerceptionConfig(task="uncapping"), TrainConfig(), 4, 16, {steps})))
"""


def run_once(policy: str | None, threads: int, steps: int) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if policy is not None:
        env["OMP_WAIT_POLICY"] = policy
    code = BENCH.format(threads=threads, steps=steps)
    load_before = os.getloadavg()[0]
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    return {"policy": policy or "default", "load_1min_before": load_before, "time": time.time(), **result}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=4, help="default/PASSIVE pairs, alternating")
    parser.add_argument("--threads", type=int, default=2, help="torch threads (paper-cpu trains with 2)")
    parser.add_argument("--steps", type=int, default=4, help="training steps per run")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent)
    args = parser.parse_args()
    runs = []
    for pair in range(args.pairs):
        order = (None, "PASSIVE") if pair % 2 == 0 else ("PASSIVE", None)
        for policy in order:
            runs.append(run_once(policy, args.threads, args.steps))
            print(
                f"{runs[-1]['policy']:8s} {runs[-1]['train_samples_per_s']:7.1f} samples/s  load {runs[-1]['load_1min_before']:.2f}"
            )
    summary = {
        policy: {
            "median_samples_per_s": statistics.median(r["train_samples_per_s"] for r in runs if r["policy"] == policy),
            "n": sum(r["policy"] == policy for r in runs),
        }
        for policy in ("default", "PASSIVE")
    }
    summary["ratio"] = summary["PASSIVE"]["median_samples_per_s"] / summary["default"]["median_samples_per_s"]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "runs.json").write_text(
        json.dumps({"config": vars(args) | {"out": str(args.out)}, "runs": runs}, indent=1)
    )
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
