"""Usage: PYTHONPATH=. python results/heuristic/physics-variants/physics_variants.py N | tee .../variants.txt

Oracle and heuristic on every task/split: current harness vs lid damping x0.5 (laptop, box),
vs the hand drive's velocity target following its waypoints, vs both.  Monkeypatched; n per cell."""
import sys, json, dataclasses, numpy as np
from pathlib import Path
from collections import Counter
import sim_harness.primitive as prim
import sim_harness.scene as sc
from sim_harness.assets.sapien_io import load_articulation
from sim_harness.env import BimanualEnv, EnvConfig
from sim_harness.evaluate import plan_episodes, run_episode, build_policy, PolicySpec
n = int(sys.argv[1])
cfg = prim.PrimitiveConfig()
orig_move = prim._HandPlan.move
def move(self, frm, to, fraction):
    steps = cfg.pull_steps if to is self.pull else cfg.approach_steps
    self.hand.drive.set_drive_velocity_target((to - frm) / (steps / 240.0) if fraction < 1.0 else np.zeros(3), np.zeros(3))
    orig_move(self, frm, to, fraction)
def load_half(scene, asset, *a, **k):
    if asset.category in ("laptop", "box"):
        asset = dataclasses.replace(asset, joint=dataclasses.replace(asset.joint, damping=asset.joint.damping * 0.5))
    return load_articulation(scene, asset, *a, **k)
out = {}
for variant in ("current", "lid-damping-x0.5", "velocity-target", "both"):
    prim._HandPlan.move = move if variant in ("velocity-target", "both") else orig_move
    sc.load_articulation = load_half if variant in ("lid-damping-x0.5", "both") else load_articulation
    env = BimanualEnv(EnvConfig(dual_check=True, render=False))
    for policy in ("oracle", "heuristic"):
        pol = build_policy(PolicySpec(policy))
        for task in ("unfolding", "opening", "uncapping", "closing", "capping"):
            cells = []
            for split in ("train-test", "novel-seen", "novel-unseen"):
                rs = [run_episode(env, pol, e) for e in plan_episodes(task, split, n, 0)]
                s = sum(r["success"] for r in rs); solo = sum(bool(r["solo1_success"]) or bool(r["solo2_success"]) for r in rs)
                out[f"{variant}/{policy}/{task}/{split}"] = {"success": s, "n": n, "solo_relabelled": solo, "valid": sum(r["valid"] for r in rs)}
                cells.append(f"{split} {s}/{n} (solo {solo})")
            print(f"{variant:17s} {policy:9s} {task:9s} " + " | ".join(cells), flush=True)
    env.close()
Path(__file__).with_name("variants.json").write_text(json.dumps(out, indent=1))
