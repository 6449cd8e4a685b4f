"""For every imported lid (laptops, boxes, suitcases): the oracle's lid-grasp radius r from the
hinge, the change a success needs (0.1 of the joint's range), and the straight pull
r tan(0.1 range) that turns the lid that far with the base held still. Geometry from each
import's meta.json in the asset cache (run `biadapt assets import` first); no simulation.

Usage: PYTHONPATH=. python results/harness-4-real/pull_needed.py
"""

import argparse

import numpy as np

from sim_harness.assets.instances import load_instance
from sim_harness.assets.partnet.registry import read_index

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.parse_args()
print("| instance | r (m) | needed (rad) | pull needed (m) |")
print("|---|---|---|---|")
for instance_id in sorted(read_index()):
    if not instance_id.split("/")[0].endswith(("Laptop", "Box", "Suitcase")):
        continue
    asset = load_instance(instance_id)
    joint = asset.joint
    axis = np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis)
    arm = np.asarray(asset.grasps["moving"].point, dtype=float)  # the moving frame sits on the joint
    r = float(np.linalg.norm(arm - (arm @ axis) * axis))
    need = 0.1 * (joint.upper - joint.lower)
    print(f"| {instance_id} | {r:.3f} | {need:.3f} | {r * np.tan(need):.3f} |")
