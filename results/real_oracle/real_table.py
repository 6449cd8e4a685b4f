"""Oracle or heuristic on every imported real object, per (task, category): 2 episodes per
instance, dual check on.

Usage (after importing as configs/paper-real.json does):
    OUT=results/real_oracle/results-wall-masses.json PYTHONPATH=. python results/real_oracle/real_table.py oracle
    OUT=results/real_oracle/heuristic-results-wall-masses.json PYTHONPATH=. python results/real_oracle/real_table.py heuristic
An optional second argument restricts the cells (task/Category,...); VERBOSE=1 prints every episode."""

import argparse
import json
import os
import sys
from collections import Counter

from sim_harness.assets.partnet import read_index
from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import PolicySpec, build_policy, plan_episodes, run_episode

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("policy", help="oracle | heuristic")
parser.add_argument("cells", nargs="?", default="", help="only these cells, task/Category,... (default: all)")
args = parser.parse_args()
if "OUT" not in os.environ:
    sys.exit("set OUT to the JSON file to write")
policy_name = args.policy
only = args.cells.split(",") if args.cells else None
ids = sorted(read_index())
cells = {
    "opening": ["Laptop", "Box"],
    "closing": ["Laptop", "Box", "Suitcase"],
    "unfolding": ["PivotTool"],
    "uncapping": ["Capped"],
    "capping": ["Capped"],
}
env = BimanualEnv(EnvConfig(dual_check=True, render=False))
pol = build_policy(PolicySpec(policy_name))
out = []
for task, cats in cells.items():
    for cat in cats:
        if only and f"{task}/{cat}" not in only:
            continue
        inst = [i for i in ids if i.startswith(f"partnet:{cat}/")]
        if task == "capping":
            inst = [i for i in inst if not i.endswith("101305")]
        eps = plan_episodes(task, "x", 2 * len(inst), 0, inst)
        rs = []
        for e in eps:
            try:
                rs.append(run_episode(env, pol, e))
            except Exception as ex:  # noqa: BLE001  (a failed episode is tabled as an error, the rest still run)
                rs.append(
                    {
                        "instance_id": e.instance_id,
                        "success": False,
                        "valid": False,
                        "invalid_reason": f"error: {ex}"[:80],
                        "joint_delta": 0,
                        "object_shift": 0,
                        "tilt_deg": 0,
                    }
                )
        s = sum(r["success"] for r in rs)
        v = sum(r["valid"] for r in rs)
        inv = Counter(r["invalid_reason"] for r in rs if not r["valid"])
        print(f"{policy_name} {task}/{cat}: {s}/{len(rs)} success, {v} valid, {dict(inv)}", flush=True)
        if os.environ.get("VERBOSE"):
            for r in rs:
                print(
                    "   ",
                    r["instance_id"],
                    r["success"],
                    r.get("raw_success"),
                    r["valid"],
                    r["invalid_reason"],
                    round(r["joint_delta"], 3),
                    round(r["object_shift"], 3),
                    round(r["tilt_deg"], 1),
                )
        out.append({"task": task, "category": cat, "results": rs})
json.dump(out, open(os.environ["OUT"], "w"), default=str)
