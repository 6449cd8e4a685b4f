"""One rendered observation of an object instance, without running an interaction.

For the correspondence evaluation and for pictures: the same camera placement and
keypoint projection as the environment's reset.
"""

from __future__ import annotations

from biadapt.observation import Observation


def observe_instance(
    instance_id: str, joint_q: float | None = None, seed: int = 0, task: str | None = None, env=None
) -> Observation:
    """Render an instance (``pen-3`` or ``partnet:Pen/102939``) at joint value ``joint_q``
    (default: the start that ``task``, or the instance's first task, samples).  Pass ``env``
    to reuse a renderer across calls."""
    from sim_harness.env import BimanualEnv

    env = env or BimanualEnv()
    family_task = task or default_task(instance_id)
    options: dict[str, object] = {"object": instance_id, "task": family_task}
    if joint_q is not None:
        options["joint_value"] = joint_q
    observation, _ = env.reset(seed=seed, options=options)
    return observation


def default_task(instance_id: str) -> str:
    """The first task an instance fits (procedural: its joint family's first task)."""
    from sim_harness.assets import get_category, is_imported, split_instance_id

    if is_imported(instance_id):
        from sim_harness.assets.partnet import imported_info

        return imported_info(instance_id)["tasks"][0]
    return "unfolding" if get_category(split_instance_id(instance_id)[0]).family == "revolute" else "uncapping"
