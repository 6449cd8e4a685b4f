"""Learned policies, reached through the thin client: the harness never loads a network.

``ours`` asks ``/map`` for candidate contact pairs (semantic correspondence from the
supporting set) and ``/propose`` to orient and rank them; ``dualafford`` and
``m-where2act`` call ``/propose`` without candidates, so contacts come from the served
model's affordance heads (which variant of network is served is the checkpoint's own).
The best-ranked pair is executed.
"""

from __future__ import annotations

from client import BiAdaptClient
from sim_harness.primitive import GripperAction

LEARNED_POLICIES = ("ours", "dualafford", "m-where2act")


class RemotePolicy:
    def __init__(self, spec, n_samples: int = 32, k_candidates: int = 8):
        if spec.name not in LEARNED_POLICIES:
            raise ValueError(f"unknown policy {spec.name!r}; expected heuristic or one of {', '.join(LEARNED_POLICIES)}")
        if not spec.server_url:
            raise ValueError(f"policy {spec.name!r} needs a server URL (or a checkpoint to serve locally)")
        self.name = spec.name
        self.client = BiAdaptClient(spec.server_url, timeout=120.0)
        self.n_samples = n_samples
        self.k_candidates = k_candidates

    def act(self, env, observation, episode) -> tuple[GripperAction, GripperAction]:
        candidates = None
        if self.name == "ours":
            candidates = self.client.map_observation(observation, episode.task, k=self.k_candidates, seed=episode.seed).candidates()
        result = self.client.propose(observation.points, episode.task, candidates, n_samples=self.n_samples, top_k=1, seed=episode.seed)
        best = result.actions[0]
        return GripperAction(best.p1, best.R1), GripperAction(best.p2, best.R2)
