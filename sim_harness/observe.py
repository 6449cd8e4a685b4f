"""One rendered observation of an object instance, without running an interaction.

For the correspondence evaluation and for pictures: the same camera placement and
keypoint projection as the environment's reset.
"""

from __future__ import annotations

from biadapt.observation import Observation


def observe_instance(category: str, index: int, joint_q: float | None = None, seed: int = 0, task: str | None = None, env=None) -> Observation:
    """Render ``category-index`` at joint value ``joint_q`` (default: the start that ``task``,
    or the first task of the category's joint family, samples).  Pass ``env`` to reuse a
    renderer across calls."""
    from sim_harness.env import BimanualEnv

    env = env or BimanualEnv()
    family_task = task or _default_task(category)
    options = {"object": f"{category}-{index}", "task": family_task}
    if joint_q is not None:
        options["joint_value"] = joint_q
    observation, _ = env.reset(seed=seed, options=options)
    return observation


def _default_task(category: str) -> str:
    from sim_harness.assets import get_category

    return "unfolding" if get_category(category).family == "revolute" else "uncapping"
