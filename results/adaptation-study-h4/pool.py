"""Pools the loops of several `biadapt adaptation-study` outputs into one results.json and
table.md (the same statistics the command computes over the loops of one run):

    .venv/bin/python results/adaptation-study-h4/pool.py results/adaptation-study-h4/paper-cpu-seed0/{capping,closing} \\
        --out results/adaptation-study-h4/paper-cpu-seed0/pooled
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from experiments.adaptation_study import markdown, pooled


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("studies", nargs="+", type=Path, help="folders holding a study's results.json")
    parser.add_argument("--out", type=Path, required=True, help="folder for the pooled results.json and table.md")
    parser.add_argument("--bootstrap", type=int, default=1000, help="resamples per interval")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    parts = [json.loads((folder / "results.json").read_text()) for folder in args.studies]
    loops = [loop for part in parts for loop in part["loops"]]
    names = {tuple(loop["recipes"]) for loop in loops}
    if len(names) != 1:
        raise SystemExit(f"the studies ran different recipe grids: {sorted(names)}")
    summary = {
        "seed_dir": ", ".join(sorted({part["seed_dir"] for part in parts})),
        "loops": loops,
        "skipped": [s for part in parts for s in part.get("skipped", [])],
        "pooled": pooled(loops, args.bootstrap, args.seed),
        "pooled_from": [str(folder) for folder in args.studies],
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(summary))
    (args.out / "table.md").write_text(markdown(summary))
    print((args.out / "table.md").read_text())


if __name__ == "__main__":
    main()
