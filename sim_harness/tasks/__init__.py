"""The five bimanual tasks, one module each, registered by name in ``TASK_REGISTRY``."""

from sim_harness.tasks import capping, closing, opening, uncapping, unfolding  # noqa: F401  (registers)
from sim_harness.tasks.base import TASK_REGISTRY, SimTask, SuccessCriteria


def get_sim_task(name: str) -> SimTask:
    from biadapt.tasks import get_task

    return TASK_REGISTRY[get_task(name).name]


__all__ = ["TASK_REGISTRY", "SimTask", "SuccessCriteria", "get_sim_task"]
