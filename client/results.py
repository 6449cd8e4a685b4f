"""Typed, numpy-valued results (and the interaction record that /adapt takes)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contract import schemas
from contract.wire import decode_array


def _with_arrays(fields: dict, keys: tuple[str, ...]) -> dict:
    """The wire's nested lists as float64 arrays."""
    return fields | {key: np.asarray(fields[key], dtype=np.float64) for key in keys}


@dataclass
class CandidatePair:
    """Two contact points on the target, mapped from a source: pixels and world points."""

    uv1: np.ndarray  # (2,)
    uv2: np.ndarray
    p1: np.ndarray  # (3,) world
    p2: np.ndarray
    point_index1: int
    point_index2: int
    similarity1: float
    similarity2: float
    source_id: str
    perturbation: int = 0  # 0: the mapped pair; j >= 1: its j-th local perturbation

    @classmethod
    def from_wire(cls, out: schemas.CandidatePairOut) -> CandidatePair:
        return cls(**_with_arrays(out.model_dump(), ("uv1", "uv2", "p1", "p2")))


@dataclass
class MapResult:
    version: str | None
    backbone: str
    pairs: list[CandidatePair]
    points: np.ndarray | None  # (N, 3) cloud built by the server from depth, else None
    spread: dict | None = None  # n_candidates, n_sources, median_distance_m, min_distance_m

    def candidates(self) -> np.ndarray:
        """(K, 2, 3) float32 contact pairs, the form /propose takes."""
        return np.array([[p.p1, p.p2] for p in self.pairs], dtype=np.float32).reshape(-1, 2, 3)

    @classmethod
    def from_wire(cls, out: schemas.MapResponse) -> MapResult:
        points = None if out.points is None else decode_array(out.points, "points")
        spread = None if out.spread is None else out.spread.model_dump()
        return cls(out.version, out.backbone, [CandidatePair.from_wire(p) for p in out.pairs], points, spread)


@dataclass
class ProposedAction:
    """A bimanual action u1 = (p1, R1), u2 = (p2, R2); R has the gripper axes as columns."""

    p1: np.ndarray
    R1: np.ndarray
    q1: np.ndarray  # (w, x, y, z)
    p2: np.ndarray
    R2: np.ndarray
    q2: np.ndarray
    pull1: np.ndarray
    pull2: np.ndarray
    score1: float
    score2: float
    score: float
    candidate_index: int | None

    @classmethod
    def from_wire(cls, out: schemas.ActionOut) -> ProposedAction:
        return cls(**_with_arrays(out.model_dump(), ("p1", "R1", "q1", "p2", "R2", "q2", "pull1", "pull2")))


@dataclass
class ProposeResult:
    version: str | None
    backbone: str
    actions: list[ProposedAction]  # best first

    @classmethod
    def from_wire(cls, out: schemas.ProposeResponse) -> ProposeResult:
        return cls(out.version, out.backbone, [ProposedAction.from_wire(a) for a in out.actions])


@dataclass
class InteractionRecord:
    """One trial for /adapt: the observed cloud, both actions, and whether it succeeded."""

    points: np.ndarray  # (N, 3)
    p1: np.ndarray
    R1: np.ndarray
    p2: np.ndarray
    R2: np.ndarray
    success: bool
    valid: bool = True  # False: an invalid trial (collision before the pull), itself a failure
