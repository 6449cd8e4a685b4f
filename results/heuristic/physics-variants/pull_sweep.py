"""Oracle/heuristic success vs pull distance (monkeypatched), in one process.

Usage: PYTHONPATH=. python pull_sweep.py POLICY TASK SPLIT N DISTANCES [INSTANCES]
e.g. pull_sweep.py oracle opening train-test 16 0.10,0.20, or with the 16 real laptops'
ids (partnet:Laptop/10040,...) after importing them (the split is then ignored);
VERBOSE=1 prints every episode."""

import argparse
import os

import numpy as np

import sim_harness.primitive as prim
from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import PolicySpec, build_policy, plan_episodes, run_episode

VERBOSE = bool(os.environ.get("VERBOSE"))
parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("policy")
parser.add_argument("task")
parser.add_argument("split")
parser.add_argument("n", type=int, help="episodes per distance")
parser.add_argument("distances", help="pull distances in m, comma-separated")
parser.add_argument("instances", nargs="?", default="", help="instance ids, comma-separated (default: the split's)")
args = parser.parse_args()
policy_name, task, split, n = args.policy, args.task, args.split, args.n
dists = [float(x) for x in args.distances.split(",")]
instances = args.instances.split(",") if args.instances else None
env = BimanualEnv(EnvConfig(dual_check=True, render=False))
pol = build_policy(PolicySpec(policy_name))
eps = plan_episodes(task, split, n, 0, instances)
for d in dists:
    prim._pull_distance = lambda t, d=d: d
    rs = [run_episode(env, pol, e) for e in eps]
    s = sum(r["success"] for r in rs)
    v = sum(r["valid"] for r in rs)
    from collections import Counter

    inv = Counter(r["invalid_reason"] for r in rs if not r["valid"])
    jd = np.median([r["joint_delta"] for r in rs if r["valid"]]) if v else float("nan")
    if VERBOSE:  # one line per episode
        for r in rs:
            print(
                "   ",
                r["instance_id"],
                r["success"],
                r["raw_success"],
                r["valid"],
                r["invalid_reason"],
                round(r["joint_delta"], 3),
                round(r["object_shift"], 3),
                round(r["tilt_deg"], 1),
            )
    print(
        f"{policy_name} {task} {split} pull {d:.2f}: {s}/{len(rs)} success, {v} valid, median |dq| valid {jd:.3f}, {dict(inv)}",
        flush=True,
    )
