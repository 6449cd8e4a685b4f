"""How much do early contacts cost a cell? Re-runs the seeded episodes that a cell lost to
``early_contact`` with that one check off (the hand may touch the object anywhere on its
approach; palm, penetration and hand-hand checks stay), and counts what they end in then.
Scripted policies act alone; a learned one is served from the run's checkpoints (the version
each episode used), and its lost episodes are first re-run with the check on, to show they
reproduce. A diagnostic, not part of the package (README here).

Usage: PYTHONPATH=<checkout> python early_contact_counterfactual.py RUN/seed-S CELL_KEY
       e.g. runs/paper-cpu-harness2/seed-0 ours.mapped-b50.opening.novel-unseen"""
import json
import sys
from contextlib import nullcontext
from pathlib import Path

import sim_harness.primitive as primitive
from experiments.pipeline import robot_env
from sim_harness.evaluate import SCRIPTED_POLICIES, Episode, PolicySpec, build_policy, run_episode

run, key = Path(sys.argv[1]), sys.argv[2]
policy_name, task = key.split(".")[0], key.split(".")[2]
rows = sorted((json.loads(line) for line in open(run / "episodes" / f"{key}.jsonl")), key=lambda r: r["index"])[:100]
lost = [r for r in rows if r["invalid_reason"] == "early_contact"]
learned = policy_name not in SCRIPTED_POLICIES


def serving():
    if not learned:
        return nullcontext((None, None))
    from sim_harness.serving import local_server

    return local_server([], run / "support")


def outcomes(client, policy, env):
    counts = {}
    for r in lost:
        if learned:
            client.activate(r["version"])
        row = run_episode(env, policy, Episode(r["index"], r["instance_id"], task, r["seed"]))
        name = "success" if row["success"] else (row["invalid_reason"] or "valid failure")
        counts[name] = counts.get(name, 0) + 1
    return counts


with serving() as (url, token):
    client = None
    if learned:
        from client import BiAdaptClient
        from client.bundle import pack_checkpoint_dir

        client = BiAdaptClient(url, token=token, timeout=300.0)
        for version in sorted({r["version"] for r in lost}):
            bundles = list(run.glob(f"adapt/*/*/bundles/{version}.tar"))
            blob = bundles[0].read_bytes() if bundles else pack_checkpoint_dir(run / "models" / version)
            client.import_checkpoint(blob, version)
    env, policy = robot_env(False), build_policy(PolicySpec(policy_name, url))
    result = {"cell": key, "episodes": len(rows), "early_contact": len(lost)}
    if learned:
        result["rerun_with_the_check"] = outcomes(client, policy, env)
    check = primitive._ContactGuard.check
    primitive._ContactGuard.check = lambda self, early: check(self, False)  # the approach counts as late throughout
    result["without_the_check"] = outcomes(client, policy, env)
print(json.dumps(result))
