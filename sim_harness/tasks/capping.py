"""Capping: The cap starts slid off along its axis; the parts must come together."""

from sim_harness.tasks.base import SimTask, register_task


@register_task
class CappingTask(SimTask):
    name = "capping"
    start_fraction = (0.6, 0.8)
