"""Oracle success vs finger force and hinge damping (monkeypatched), with solo outcomes.

Usage: PYTHONPATH=. python grip_sweep.py oracle opening train-test 16 15:1,30:1,15:0.5,30:0.5
(each FORCE:FACTOR is the finger force limit in N and a factor on the hinge damping)."""

import argparse
import dataclasses
from collections import Counter

import numpy as np

import sim_harness.assets.sapien_io as sio
import sim_harness.gripper as gr
from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import PolicySpec, build_policy, plan_episodes, run_episode

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("policy")
parser.add_argument("task")
parser.add_argument("split")
parser.add_argument("n", type=int, help="episodes per grid point")
parser.add_argument("grid", help="FORCE:FACTOR,...")
parser.add_argument("instances", nargs="?", default="", help="instance ids, comma-separated (default: the split's)")
args = parser.parse_args()
policy_name, task, split, n = args.policy, args.task, args.split, args.n
grid = [tuple(float(x) for x in g.split(":")) for g in args.grid.split(",")]  # force:damping_factor
instances = args.instances.split(",") if args.instances else None
orig_init = gr.FlyingGripper.__init__
orig_load = sio.load_articulation
for force, dfac in grid:

    def init(self, scene, name, color=(0.85, 0.85, 0.9), drive=None, force=force):
        orig_init(self, scene, name, color, dataclasses.replace(gr.GripperDrive(), finger_force_limit=force))

    gr.FlyingGripper.__init__ = init

    def load(scene, asset, *a, dfac=dfac, **k):
        asset = dataclasses.replace(asset, joint=dataclasses.replace(asset.joint, damping=asset.joint.damping * dfac))
        return orig_load(scene, asset, *a, **k)

    sio.load_articulation = load
    import sim_harness.scene as sc

    sc.load_articulation = load
    env = BimanualEnv(EnvConfig(dual_check=True, render=False))
    pol = build_policy(PolicySpec(policy_name))
    rs = [run_episode(env, pol, e) for e in plan_episodes(task, split, n, 0, instances)]
    env.close()
    s = sum(r["success"] for r in rs)
    raw = sum(bool(r["raw_success"]) for r in rs)
    v = sum(r["valid"] for r in rs)
    solo = sum(bool(r["solo1_success"]) or bool(r["solo2_success"]) for r in rs)
    jd = np.median([abs(r["joint_delta"]) for r in rs if r["valid"]]) if v else float("nan")
    inv = Counter(r["invalid_reason"] for r in rs if not r["valid"])
    print(
        f"{task} {split} force {force:g} damping x{dfac:g}: success {s}/{len(rs)} raw {raw} solo-relabelled {solo} valid {v} median|dq| {jd:.3f} {dict(inv)}",
        flush=True,
    )
