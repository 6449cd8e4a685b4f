"""Opening: Lids start 35-55% open, so their free edge stands clear of the ground for a hand; they must open further."""

from sim_harness.tasks.base import SimTask, register_task


@register_task
class OpeningTask(SimTask):
    name = "opening"
    start_fraction = (0.35, 0.55)
