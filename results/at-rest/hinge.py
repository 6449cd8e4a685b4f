"""A diagnostic, not part of the package: a scripted policy on a cell's seeded episodes in one
process, with the lid hinges (revolute joints damped 20 N*m*s/rad or more: laptops, boxes and
the real lids that take their physics) changed in memory (nothing is written). Prints each
episode's outcome and whether its start was at rest (``sim_harness.solvable.rest_motion``),
then a summary line. With ``--replay``, the recorded episodes of evaluation logs (their start
states and actions, whichever method chose them) are rerun instead, and each file's line
counts the logged successes that the changed hinge keeps and loses, and those it adds.

  --hinge none : as the harness is (a viscous damping c: it slows a lid, never holds it)
  --hinge B    : a friction hinge, a damping drive of damping --D capped at c x 0.5 rad/s
                 (the viscous hinge's resistance at about the pull's speed), so the lid is held
                 where it is left and resists a pull about as before
  --hinge A    : the same capped at 1.5 x the lid's largest gravity torque (m g d)

Usage: [BIADAPT_SPLITS=configs/splits-real.json] PYTHONPATH=. python results/at-rest/hinge.py \\
    opening train-test 50 --policy oracle --hinge B
       PYTHONPATH=. python results/at-rest/hinge.py --hinge B --replay results/paper-cpu-h4/seed-0/episodes/ours.*.closing.*
"""

import argparse

import numpy as np

import sim_harness.scene as scene_module
from sim_harness.assets.instances import load_instance
from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import PolicySpec, build_policy, plan_episodes
from sim_harness.jsonl import read_json_lines
from sim_harness.primitive import actions_from_fields
from sim_harness.solvable import rest_motion
from sim_harness.tasks import get_sim_task

LID_DAMPING = 20.0  # N*m*s/rad: laptops (32) and boxes (24) and what imports them; pivot tools are 2.4-3.2
PULL_SPEED = 0.5  # rad/s: about a lid's speed under the 0.2 m/s pull, 0.35-0.4 m from its hinge

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("task", nargs="?")
parser.add_argument("split", nargs="?")
parser.add_argument("n", type=int, nargs="?", help="episodes (biadapt eval's seeded list, seed 0)")
parser.add_argument("--replay", nargs="+", help="evaluation logs (.jsonl or .jsonl.gz) to rerun instead")
parser.add_argument("--policy", default="oracle", help="oracle | heuristic")
parser.add_argument("--hinge", default="none", choices=["none", "A", "B"])
parser.add_argument("--D", type=float, default=400.0, help="the friction hinge's damping (N*m*s/rad)")
args = parser.parse_args()
if not args.replay and args.n is None:
    parser.error("give task, split and n, or --replay FILES")
loaded = scene_module.load_articulation


def with_hinge(scene, asset, *rest, **options):
    articulation = loaded(scene, asset, *rest, **options)
    if args.hinge != "none" and asset.joint.type == "revolute" and asset.joint.damping >= LID_DAMPING:
        (joint,) = articulation.get_active_joints()
        lid = joint.get_child_link()
        if args.hinge == "A":
            frame = joint.get_global_pose().to_transformation_matrix()
            axis, origin = frame[:3, 0], frame[:3, 3]
            arm = np.asarray((lid.entity_pose * lid.cmass_local_pose).p) - origin
            limit = 1.5 * lid.mass * 9.81 * np.linalg.norm(arm - (arm @ axis) * axis)
        else:
            limit = asset.joint.damping * PULL_SPEED
        joint.set_drive_properties(0.0, args.D, limit)
    return articulation


def replay(path: str) -> str:
    """Rerun a log's episodes; logged successes kept / lost under this hinge, and new ones."""
    kept = lost = gained = 0
    for row in read_json_lines(path):
        env.reset(seed=int(row["seed"]), options={"object": row["instance_id"], "task": row["task"]})
        success = env.step(actions_from_fields(row))[4]["success"]
        kept += row["success"] and success
        lost += row["success"] and not success
        gained += success and not row["success"]
    return f"{path}: logged {kept + lost}, kept {kept}, lost {lost}, gained {gained} (hinge {args.hinge})"


def run_policy() -> None:
    policy = build_policy(PolicySpec(args.policy))
    episodes = plan_episodes(args.task, args.split, args.n, 0, None)
    successes = valid = at_rest = 0
    for episode in episodes:
        asset = load_instance(episode.instance_id)
        env.reset(seed=episode.seed, options={"object": asset, "task": args.task})
        info = env.step(policy.act(env, None, episode))[4]
        # A fresh reset again: PhysX's contact caches survive a state restore, so each measure
        # starts from its own reset, as `biadapt eval` and `check solvable` do.
        env.reset(seed=episode.seed, options={"object": asset, "task": args.task})
        rest = rest_motion(env)
        at_rest += rest["at_rest"]
        successes += info["success"]
        valid += info["invalid_reason"] is None
        need = get_sim_task(args.task).required_change(asset.joint)
        verdict = "S" if info["success"] else ("raw" if info.get("raw_success") else "")
        print(
            episode.instance_id,
            f"need {need:.3f} dq {info['joint_delta']:+.3f} shift {info['object_shift']:.3f}",
            info["invalid_reason"],
            verdict,
            "rest" if rest["at_rest"] else f"moves {rest}",
            flush=True,
        )
    print(
        f"{args.task} {args.split} {args.policy} hinge {args.hinge}: "
        f"success {successes}/{len(episodes)} valid {valid} at rest {at_rest}"
    )


scene_module.load_articulation = with_hinge
env = BimanualEnv(EnvConfig(render=False))
if args.replay:
    for log in args.replay:
        print(replay(log), flush=True)
else:
    run_policy()
