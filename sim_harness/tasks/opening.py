"""Opening: Lids start partly open so their edge can be grasped; they must open further."""

from sim_harness.tasks.base import SimTask, register_task


@register_task
class OpeningTask(SimTask):
    name = "opening"
    start_fraction = (0.25, 0.45)
