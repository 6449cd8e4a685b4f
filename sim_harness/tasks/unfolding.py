"""Unfolding: Scissors and pliers start folded; the handles must swing apart."""

from sim_harness.tasks.base import SimTask, register_task


@register_task
class UnfoldingTask(SimTask):
    name = "unfolding"
    start_fraction = (0.0, 0.08)
