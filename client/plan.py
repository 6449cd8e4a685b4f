"""From an observation to ranked actions: ``/map`` for candidate contacts (unless they come
from the networks' affordance heads), then ``/propose`` on them, both answered by the same
version.  The one such path, for the harness's learned policies, the adaptation loop and
``biadapt propose``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from client.client import BiAdaptClient
from client.results import CandidatePair, MapResult, ProposedAction, ProposeResult


@dataclass(frozen=True)
class Plan:
    mapped: MapResult | None  # None: contacts from the affordance heads
    ranked: ProposeResult

    def pair_of(self, action: ProposedAction) -> CandidatePair | None:
        """The mapped pair an action was proposed on (None without /map)."""
        if self.mapped is None:
            return None
        if action.candidate_index is None:
            raise ValueError("an action proposed on mapped candidates must name its candidate (candidate_index)")
        return self.mapped.pairs[action.candidate_index]


def map_then_propose(
    client: BiAdaptClient,
    observation: Any,
    task: str,
    mapped: bool,
    *,
    k: int = 5,
    perturbations: int = 0,
    n_samples: int = 32,
    top_k: int = 5,
    orientations: int = 1,
    seed: int = 0,
    version: str | None = None,
) -> Plan:
    """``observation`` is a ``biadapt.observation.Observation`` as the robot sees it (its
    ``robot_view()``); ``mapped`` asks /map for up to ``k`` distinct pairs (each with
    ``perturbations`` variants) first; ``version`` (default: the task's active one) answers both."""
    found = (
        client.map_observation(observation, task, k=k, seed=seed, perturbations=perturbations, version=version)
        if mapped
        else None
    )
    ranked = client.propose(
        observation.points,
        task,
        None if found is None else found.candidates(),
        n_samples=n_samples,
        top_k=top_k,
        seed=seed,
        orientations=orientations,
        version=version,
    )
    return Plan(found, ranked)
