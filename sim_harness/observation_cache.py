"""Rendered observations of settled start states, reused across the methods of an evaluation.

Every method, budget and variant of the experiment's cells is evaluated on the same seeded
episodes, so the same (task, instance, seed) start state is rendered once per cell; on the
software Vulkan driver a render costs far more than building and settling the scene.  What is
reused is only the observation (RGB, depth, segmentation, cloud; it depends on the settled
state, the camera placement, the camera and depth-noise settings and the seed's random
stream, nothing else).  The physics is not reused: each reset still builds a fresh scene,
loads the object and settles it (PhysX keeps contact caches that a state snapshot does not
restore, see ``BimanualEnv._load``), so a trial runs exactly as it does without the cache.

The key hashes everything the observation depends on, including the settled state's bytes
and the placement, so a state that settles differently can never be served another's
picture.  The cache lives in one worker's memory for one evaluation (the pipeline sends all
of a state's episodes to one worker, back to back), so the renderer and the asset files
cannot change under it.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import TYPE_CHECKING

from biadapt.lru import Lru

if TYPE_CHECKING:
    from biadapt.observation import Observation

MAX_OBSERVATIONS = 8  # about 3 MB each at 448 x 448; the pipeline needs one (a state's episodes run back to back)


class ObservationCache:
    """The last ``MAX_OBSERVATIONS`` observations by key; ``renders`` and ``reuses`` count
    misses and hits (what ``results/performance/eval-cache`` reports)."""

    def __init__(self, max_entries: int = MAX_OBSERVATIONS):
        if max_entries < 1:
            raise ValueError(f"an observation cache holds at least one entry, not {max_entries}")
        self._entries: Lru[str, Observation] = Lru(max_entries)
        self.renders = 0
        self.reuses = 0

    def get(self, key: str, render: Callable[[], Observation]) -> Observation:
        """The observation under ``key``, rendered by ``render`` on a miss; always a copy, so a
        caller that edits its observation cannot change the next episode's."""
        kept = self._entries.get(key)
        if kept is None:
            kept = render()
            self._entries.put(key, kept)
            self.renders += 1
        else:
            self.reuses += 1
        return copy.deepcopy(kept)
