"""Learned policies, reached through the thin client: the harness never loads a network.

What each learned method asks the server is its ``sim_harness.methods.Method``: ``ours``
maps contacts first, ``dualafford`` and ``m-where2act`` take them from the served model's
affordance heads (which variant of network is served is the checkpoint's own).  The
best-ranked pair is executed; with ``feasible_only``, the best-ranked of the top
``FEASIBLE_CANDIDATES`` that passes the client's feasibility check on the observed cloud
(``client.feasibility``), or the best-ranked when none does; the episode's row then says
which (``executed_rank``, ``feasible``: whether any passed).
"""

from __future__ import annotations

from client import BiAdaptClient, map_then_propose
from client.feasibility import first_feasible
from sim_harness.methods import FEASIBLE_CANDIDATES, LEARNED_POLICIES, METHODS
from sim_harness.primitive import GripperAction


class RemotePolicy:
    def __init__(self, spec, n_samples: int = 32, k_candidates: int = 8):
        if spec.name not in LEARNED_POLICIES:
            raise ValueError(
                f"unknown policy {spec.name!r}; expected heuristic or one of {', '.join(LEARNED_POLICIES)}"
            )
        if not spec.server_url:
            raise ValueError(f"policy {spec.name!r} needs a server URL (or a checkpoint to serve locally)")
        self.name = spec.name
        self.method = METHODS[spec.name]
        self.version = spec.version
        self.client = BiAdaptClient(spec.server_url, timeout=120.0)
        self.n_samples = n_samples
        self.k_candidates = k_candidates
        self.feasible_only = spec.feasible_only
        self.choice: dict = {}  # what the last act() chose, for the episode's row (feasible-only)

    def act(self, env, observation, episode) -> tuple[GripperAction, GripperAction]:
        plan = map_then_propose(
            self.client,
            observation,
            episode.task,
            self.method.contacts == "mapped",
            k=self.k_candidates,
            n_samples=self.n_samples,
            top_k=FEASIBLE_CANDIDATES if self.feasible_only else 1,
            seed=episode.seed,
            version=self.version,
        )
        ranked = plan.ranked.actions
        if self.feasible_only:
            feasible = first_feasible(ranked, observation.points, episode.task)
            self.choice = {"executed_rank": feasible or 0, "feasible": feasible is not None}
        best = ranked[self.choice.get("executed_rank", 0)]
        return GripperAction(best.p1, best.R1), GripperAction(best.p2, best.R2)
