"""How much do early contacts cost a scripted policy's opening? Re-runs the seeded episodes that
a cell lost to ``early_contact`` with that one check off (the hand may touch the object anywhere
on its approach; palm, penetration and hand-hand checks stay), and counts which then succeed.
A diagnostic, not part of the package (README here).

Usage: PYTHONPATH=<checkout> python early_contact_counterfactual.py EPISODES.jsonl POLICY TASK"""
import json
import sys

import sim_harness.primitive as primitive
from experiments.pipeline import robot_env
from sim_harness.evaluate import Episode, PolicySpec, build_policy, run_episode

path, policy_name, task = sys.argv[1], sys.argv[2], sys.argv[3]
rows = sorted((json.loads(line) for line in open(path)), key=lambda r: r["index"])[:100]
lost = [r for r in rows if r["invalid_reason"] == "early_contact"]
check = primitive._ContactGuard.check
primitive._ContactGuard.check = lambda self, early: check(self, False)  # the approach counts as late throughout
env, policy = robot_env(False), build_policy(PolicySpec(policy_name))
after = [run_episode(env, policy, Episode(r["index"], r["instance_id"], task, r["seed"])) for r in lost]
reasons = {}
for r in after:
    key = "success" if r["success"] else (r["invalid_reason"] or "valid failure")
    reasons[key] = reasons.get(key, 0) + 1
print(json.dumps({"cell": path.split("/")[-1], "episodes": len(rows), "early_contact": len(lost), "without_the_check": reasons}))
