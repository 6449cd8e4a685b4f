"""OpenMP's wait policy for the networks' CPU threads, chosen before torch loads.

torch's CPU threads come from OpenMP, whose idle threads spin by default. On a machine that
also runs simulation workers or other jobs, the spinning threads take the cores the working
ones need: at a load of 4-5 on 2 cores, ``biadapt bench train`` ran 5-7 samples/s with the
default and 13-57 with ``PASSIVE`` (``results/performance/openmp-wait/``); a checkpoint
trained either way is the same to the byte (``tests/models/test_models_training.py``).
"""

from __future__ import annotations

import os

WAIT_POLICY = "PASSIVE"


def prefer_passive_waiting() -> None:
    """Set ``OMP_WAIT_POLICY`` for this process and its children unless the user set it
    (any value, even an empty one, is theirs). OpenMP reads it when torch is first imported,
    so call this before that."""
    os.environ.setdefault("OMP_WAIT_POLICY", WAIT_POLICY)
