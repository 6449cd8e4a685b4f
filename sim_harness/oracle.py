"""The oracle: each object's annotated grasps, executed with the task's pull rule.

Each object carries one hand-written grasp per part (``ObjectAsset.grasps``), written for
its shape by the asset's author: a policy that executes them knows more than any scripted
rule could (that is ``sim_harness.heuristic``, the paper's baseline), so it is reported in
its own row as ``oracle``.  Collection perturbs these grasps for training data.  The rule per
task family: hand 1 grasps the moving part, hand 2 the base part, and each is turned about
its approach axis so that its pull moves its part the way that changes the joint in the
task's direction (revolute: along the grasp's finger axis; prismatic: along approach x
finger axis, by the assets' sign convention).  So for uncapping, the two hands pull cap and
body apart; for capping, together.
"""

from __future__ import annotations

import numpy as np

from biadapt.rotations import gripper_rotation
from biadapt.tasks import get_task
from sim_harness.primitive import GripperAction


def oracle_actions(env) -> tuple[GripperAction, GripperAction]:
    """Two actions for the object and task of ``env``'s current reset."""
    spec = get_task(env.task)
    links = {link.name: link for link in env.sim.loaded_object().get_links()}
    insertion = env.config.primitive.insertion
    actions = []
    for role in ("moving", "base"):
        grasp = env.asset.grasps[role]
        pose = links[env.asset.link_of(role)].entity_pose.to_transformation_matrix()
        point = pose[:3, :3] @ np.asarray(grasp.point) + pose[:3, 3]
        approach = pose[:3, :3] @ np.asarray(grasp.approach)
        finger = pose[:3, :3] @ np.asarray(grasp.finger_axis)
        # Revolute tasks pull along y (the finger axis itself); prismatic ones along
        # z = approach x finger axis: flipping the finger axis by the task's direction
        # points either pull the right way.
        rotation = gripper_rotation(approach, spec.direction * finger)
        # The grasp point is where the fingertip centre goes; the primitive inserts past p.
        actions.append(GripperAction(point=point - rotation[:, 0] * insertion, rotation=rotation))
    return actions[0], actions[1]


class OraclePolicy:
    """The policy interface of ``sim_harness.evaluate``: it reads the assets' annotations."""

    def act(self, env, observation, episode) -> tuple[GripperAction, GripperAction]:
        return oracle_actions(env)
