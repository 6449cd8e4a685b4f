"""A learned policy the simulation harness can run: one action pair per observation."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from models.checkpoint import load_checkpoint
from models.inference import propose

CandidatesFn = Callable[[object, str], np.ndarray | None]  # (Observation, task) -> (K, 2, 3) | None


class LearnedPolicy:
    """``act`` returns the best pair of ``propose``.  Candidate contact pairs (from semantic
    correspondence) are used only by the "ours" variant; the baselines take their contacts
    from the affordance heads, as DualAfford and M-Where2Act do."""

    def __init__(self, checkpoint_path: str | Path, candidates_fn: CandidatesFn | None = None, n_samples: int = 32):
        self.model = load_checkpoint(checkpoint_path)
        self.candidates_fn = candidates_fn
        self.n_samples = n_samples

    @property
    def uses_candidates(self) -> bool:
        return self.candidates_fn is not None and self.model.cfg.variant == "ours"

    def act(self, observation, task: str, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        candidates = self.candidates_fn(observation, task) if self.uses_candidates else None
        best = propose(self.model, observation.points, task, candidates=candidates, n_samples=self.n_samples, top_k=1, seed=seed)[0]
        return best.p1, best.R1, best.p2, best.R2
