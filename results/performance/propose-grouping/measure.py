"""One `/propose`'s CPU time with the PointNet++ grouping computed anew and with it kept from
an earlier request on the same cloud (what the server's grouping memo does for every version
after the first on one start state), alternated in one process on one torch thread; checks
that both give the same answer.

    .venv/bin/python results/performance/propose-grouping/measure.py --repeats 12
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from models.inference import propose
from models.networks import PerceptionConfig, PerceptionModel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=12, help="pairs of requests, alternating which goes first")
    parser.add_argument("--points", type=int, default=5000, help="points in the observed cloud")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "runs.json")
    args = parser.parse_args()
    torch.set_num_threads(1)
    model = PerceptionModel(PerceptionConfig(task="uncapping")).eval()  # the weights do not matter for the time
    rng = np.random.default_rng(0)
    cloud = (rng.normal(size=(args.points, 3)) * 0.1).astype(np.float32)
    candidates = cloud[rng.integers(0, args.points, (16, 2))]  # the evaluation's 8 mapped pairs and 8 perturbations
    kept: dict[bytes, object] = {}

    def kept_grouping(xyz: torch.Tensor) -> torch.Tensor:
        key = xyz.numpy().tobytes()
        if key not in kept:
            kept[key] = model.group(xyz)
        grouping = kept[key]
        return model.point_features(xyz, grouping)

    def ask(point_features):
        return propose(
            model, cloud, "uncapping", candidates, n_samples=32, top_k=5, seed=3, orientations=2,
            point_features=point_features,
        )  # fmt: skip

    same = [(a.R1.tolist(), a.score) for a in ask(None)] == [(a.R1.tolist(), a.score) for a in ask(kept_grouping)]
    seconds: dict[str, list[float]] = {"fresh": [], "kept": []}
    for r in range(args.repeats):
        for name in ("fresh", "kept") if r % 2 else ("kept", "fresh"):
            start = time.process_time()
            ask(None if name == "fresh" else kept_grouping)
            seconds[name].append(time.process_time() - start)
    summary = {name: {"median_cpu_ms": 1000 * statistics.median(s), "n": len(s)} for name, s in seconds.items()}
    summary["same_answer"] = same
    args.out.write_text(json.dumps({"summary": summary, "seconds": seconds}, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
