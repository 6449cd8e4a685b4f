"""Is a proposed pair of grasps feasible, judged on what the robot has before it acts?

Two checks, on the observed cloud and the hand's own geometry and motion (``biadapt.hand``):

- ``cloud_in_approach``: observed points inside a hand's boxes (palm and open fingers, grown
  by ``margin``) anywhere along the approach before its last ``contact_margin``, where a touch
  would be an early contact;
- ``hands_overlap``: the two hands' boxes intersecting at some point of the approach (fingers
  open) or the pull (fingers closed); both hands move together.

On the adaptation loops of three seeds (``results/approach-clearance/``) the first flagged 186
of 188 early contacts and the second all 102 hand collisions.  :func:`first_feasible` picks
the best-ranked pair that passes both, for a policy that asks /propose for several;
:func:`feasible_ranks` lists them all, for a rule that chooses among them.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from biadapt.hand import TCP_OFFSET, Approach, hand_boxes
from biadapt.tasks import get_task, pull_direction_world
from client.results import ProposedAction

Hands = Sequence[tuple[np.ndarray, np.ndarray]]  # (contact point, rotation) of hand 1, then hand 2
PULL_SAMPLES = 24  # poses along the pull at which the two hands are tested against each other
APPROACH_SAMPLES = 40  # ... and along the approach (the boxes move less than their depth between two)


@dataclass(frozen=True)
class FeasibilityCheck:
    """The two checks with the hand's approach; ``margin`` grows the boxes for the cloud check
    (depth noise, and the drive's lag behind its target)."""

    approach: Approach = field(default_factory=Approach)
    margin: float = 0.003

    def cloud_in_approach(self, cloud: np.ndarray, point: np.ndarray, rotation: np.ndarray) -> int:
        """Observed points in the hand's way before the last ``contact_margin``. The hand moves
        along its own x, so each box's sweep is the box stretched back by the distance
        travelled: one containment test per box, in the palm frame at the last early pose."""
        forward = rotation[:, 0]
        last_early = point - forward * (TCP_OFFSET + self.approach.contact_margin)
        travel = self.approach.standoff - self.approach.contact_margin
        local = (np.asarray(cloud, dtype=np.float64) - last_early) @ rotation
        inside = np.zeros(len(local), dtype=bool)
        for centre, half in hand_boxes():
            d, grown = local - centre, half + self.margin
            inside |= (
                (np.abs(d[:, 1]) <= grown[1])
                & (np.abs(d[:, 2]) <= grown[2])
                & (d[:, 0] <= grown[0])
                & (d[:, 0] >= -grown[0] - travel)
            )
        return int(inside.sum())

    def hands_overlap(self, hands: Hands, task: str) -> bool:
        """Whether the two hands' boxes intersect at some sampled pose of the approach or pull."""
        reach = max(float(np.linalg.norm(np.abs(c) + h)) for c, h in hand_boxes())  # farthest box point
        (_, r1), (_, r2) = hands
        paths = [self._flange_path(point, rotation, task) for point, rotation in hands]
        for (f1, fingers_open), (f2, _) in zip(*paths, strict=True):
            if np.linalg.norm(f1 - f2) > 2 * reach:
                continue
            boxes = hand_boxes() if fingers_open else hand_boxes(opening=0.0)
            for ca, ha in boxes:
                for cb, hb in boxes:
                    if _boxes_overlap(f1 + r1 @ ca, r1, ha, f2 + r2 @ cb, r2, hb):
                        return True
        return False

    def verdict(self, hands: Hands, cloud: np.ndarray, task: str) -> str | None:
        """None for a feasible pair of hands ((point, rotation) each), else the first check it fails."""
        if any(self.cloud_in_approach(cloud, point, rotation) for point, rotation in hands):
            return "cloud_in_approach"
        if self.hands_overlap(hands, task):
            return "hands_overlap"
        return None

    def _flange_path(self, point: np.ndarray, rotation: np.ndarray, task: str) -> list[tuple[np.ndarray, bool]]:
        """(flange position, fingers open) along the approach, then along the pull."""
        forward = rotation[:, 0]
        contact_flange = point - forward * TCP_OFFSET
        gaps = np.linspace(self.approach.standoff, -self.approach.insertion, APPROACH_SAMPLES)
        grasp = contact_flange + forward * self.approach.insertion
        stroke = pull_direction_world(task, rotation) * get_task(task).pull_distance
        return [(contact_flange - forward * g, True) for g in gaps] + [
            (grasp + stroke * t, False) for t in np.linspace(0.0, 1.0, PULL_SAMPLES)
        ]


def feasible_ranks(
    actions: Sequence[ProposedAction], cloud: np.ndarray, task: str, check: FeasibilityCheck | None = None
) -> list[int]:
    """The indices (ranks) of the pairs of ``actions`` that pass both checks, in order."""
    return list(_passing(actions, cloud, task, check))


def first_feasible(
    actions: Sequence[ProposedAction], cloud: np.ndarray, task: str, check: FeasibilityCheck | None = None
) -> int | None:
    """Index of the first (best-ranked) feasible pair of ``actions``; None when none is."""
    return next(_passing(actions, cloud, task, check), None)


def _passing(
    actions: Sequence[ProposedAction], cloud: np.ndarray, task: str, check: FeasibilityCheck | None
) -> Iterator[int]:
    """The indices of the feasible pairs, checked lazily, best-ranked first."""
    check = check or FeasibilityCheck()
    return (i for i, a in enumerate(actions) if check.verdict(((a.p1, a.R1), (a.p2, a.R2)), cloud, task) is None)


def _boxes_overlap(
    c1: np.ndarray, r1: np.ndarray, h1: np.ndarray, c2: np.ndarray, r2: np.ndarray, h2: np.ndarray
) -> bool:
    """Oriented boxes (centre, axes as columns, half extents) intersect: the separating-axis test."""
    gap = c2 - c1
    for axis in (*r1.T, *r2.T, *(np.cross(a, b) for a in r1.T for b in r2.T)):
        norm = np.linalg.norm(axis)
        if norm < 1e-9:
            continue
        axis = axis / norm
        if abs(gap @ axis) > np.abs(r1.T @ axis) @ h1 + np.abs(r2.T @ axis) @ h2:
            return False
    return True
