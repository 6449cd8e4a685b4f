"""Uncapping: The cap starts on; the two parts must separate."""

from sim_harness.tasks.base import SimTask, register_task


@register_task
class UncappingTask(SimTask):
    name = "uncapping"
    start_fraction = (0.0, 0.0)
