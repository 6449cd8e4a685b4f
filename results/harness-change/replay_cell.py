"""Re-runs the seeded episodes of one evaluated cell that ended in a given way, to ask why.
Scripted policies act alone; a learned one is served from the run's own checkpoints (the
version each episode used), and the chosen episodes are first re-run as they were, to show
they reproduce.  Two questions (a diagnostic, not part of the package; README here):

  early-contact-off   the ``early_contact`` episodes with that one check off (the hand may
                      touch the object anywhere on its approach; palm, penetration and
                      hand-hand checks stay): what do they end in then?
  tilt-axes           the ``tilted`` episodes (base turned past 30 deg): how much of the turn
                      is a roll about the base's long axis (its x: sticks lie along x), and
                      how much tips that axis out of the horizontal?
  roll-free           the ``tilted`` episodes judged with the tilt measured as the tip of the
                      long axis alone (a roll is free), dual check included: what then?

Usage: PYTHONPATH=<checkout> python replay_cell.py RUN/seed-S CELL_KEY QUESTION
       e.g. runs/paper-cpu-harness2/seed-0 ours.mapped-b50.opening.novel-unseen early-contact-off"""

import argparse
import json
import sys
from contextlib import nullcontext
from pathlib import Path

import numpy as np

import sim_harness.primitive as primitive
from experiments.report import outcome_class
from sim_harness.env import BimanualEnv, robot_env_config
from sim_harness.evaluate import SCRIPTED_POLICIES, Episode, PolicySpec, build_policy, run_episode
from sim_harness.jsonl import read_json_lines

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("run", type=Path, help="a seed's run folder (or an exported copy) with episodes/")
parser.add_argument("key", help="the cell, e.g. ours.mapped-b50.opening.novel-unseen")
parser.add_argument("question", choices=("early-contact-off", "tilt-axes", "roll-free"))
args = parser.parse_args()
run, key, question = args.run, args.key, args.question
policy_name, task = key.split(".")[0], key.split(".")[2]
rows = sorted(read_json_lines(run / "episodes" / f"{key}.jsonl"), key=lambda r: r["index"])[:100]  # or its .jsonl.gz
if not rows:
    sys.exit(f"{run / 'episodes'} holds no episodes of cell {key}")
wanted = {"early-contact-off": "early_contact", "tilt-axes": "tilted", "roll-free": "tilted"}[question]
chosen = [r for r in rows if outcome_class(r) == wanted]
learned = policy_name not in SCRIPTED_POLICIES


def serving():
    if not learned:
        return nullcontext((None, None))
    from sim_harness.serving import local_server

    return local_server([], run / "support")


def replay(client, policy, env, each=None) -> dict:
    """Outcome classes of the chosen episodes; ``each(env, row)`` is called after every one."""
    counts = {}
    for r in chosen:
        if learned:
            client.activate(r["version"])
        row = run_episode(env, policy, Episode(r["index"], r["instance_id"], task, r["seed"]))
        counts[outcome_class(row)] = counts.get(outcome_class(row), 0) + 1
        if each:
            each(env, row)
    return counts


def base_rotation_probe():
    """Wraps the primitive so the base's rotation over the both-hands trial is kept."""
    kept, run_primitive = [], primitive.run_primitive

    def probed(sim, task_name, actions, config=primitive.PrimitiveConfig(), stop_after_grasp=False):
        before = sim.base_link.entity_pose.to_transformation_matrix()[:3, :3]
        outcome = run_primitive(sim, task_name, actions, config, stop_after_grasp)
        if all(a is not None for a in actions):
            kept.append((before, sim.base_link.entity_pose.to_transformation_matrix()[:3, :3]))
        return outcome

    return kept, probed


with serving() as (url, token):
    client = None
    if learned:
        from client import BiAdaptClient
        from contract.bundle import pack_checkpoint_dir

        client = BiAdaptClient(url, token=token, timeout=300.0)
        for version in sorted({r["version"] for r in chosen}):
            bundles = list(run.glob(f"adapt/*/*/bundles/{version}.tar"))
            blob = bundles[0].read_bytes() if bundles else pack_checkpoint_dir(run / "models" / version)
            client.import_checkpoint(blob, version)
    env, policy = BimanualEnv(robot_env_config()), build_policy(PolicySpec(policy_name, url))
    result = {"cell": key, "episodes": len(rows), wanted: len(chosen)}
    if question == "early-contact-off":
        if learned:
            result["rerun_as_it_was"] = replay(client, policy, env)
        check = primitive._ContactGuard.check
        primitive._ContactGuard.check = lambda self, early: check(self, False)  # the approach counts as late throughout
        result["without_the_check"] = replay(client, policy, env)
    elif question == "roll-free":
        result["rerun_as_it_was"] = replay(client, policy, env)

        def long_axis_tip(self) -> np.ndarray:
            """An 'up' whose angle to the start's is the long axis's change of elevation."""
            x = self.sim.base_link.entity_pose.to_transformation_matrix()[:3, 0]
            elevation = np.arcsin(np.clip(x[2], -1.0, 1.0))
            return np.array([np.sin(elevation), 0.0, np.cos(elevation)])

        primitive.StateProbe._up = long_axis_tip
        result["roll_free"] = replay(client, policy, env)
    else:
        import sim_harness.env as env_module

        kept, env_module.run_primitive = base_rotation_probe()
        result["rerun_as_it_was"] = replay(client, policy, env)
        turns = []
        for before, after in kept:
            x0, x1 = before[:, 0], after[:, 0]
            tip = float(np.degrees(abs(np.arcsin(np.clip(x1[2], -1, 1)) - np.arcsin(np.clip(x0[2], -1, 1)))))
            relative = before.T @ after  # in the base's own frame before the trial
            roll = float(np.degrees(np.arctan2(relative[2, 1], relative[1, 1])))
            turns.append({"roll_about_long_axis_deg": round(abs(roll), 1), "long_axis_tipped_deg": round(tip, 1)})
        result["both_hand_trials"] = turns
print(json.dumps(result))
