"""Closing: Lids and handles start well open; they must close."""

from sim_harness.tasks.base import SimTask, register_task


@register_task
class ClosingTask(SimTask):
    name = "closing"
    start_fraction = (0.6, 0.9)
