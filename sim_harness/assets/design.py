"""What a category generator returns: the parts, the joint and the hand-written grasps of
one instance, before any file is written."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .asset import Grasp
from .geometry import Piece

ROLES = ("base", "moving")


def as_xyz(values) -> tuple[float, float, float]:
    """Any 3-vector as a tuple of three floats."""
    x, y, z = (float(v) for v in values)
    return x, y, z


@dataclass
class Design:
    """Geometry in link frames: ``base`` pieces in the root frame, ``moving`` pieces in the
    child frame, which sits at ``origin`` with the root's orientation when q = 0.
    ``keypoints`` map a shared keypoint name to (role, xyz in that role's frame)."""

    base_link: str
    moving_link: str
    base: list[Piece]
    moving: list[Piece]
    joint_type: str
    axis: tuple[float, float, float]
    origin: tuple[float, float, float]
    lower: float
    upper: float
    keypoints: dict[str, tuple[str, tuple[float, float, float]]]
    grasps: dict[str, Grasp]

    def __post_init__(self) -> None:
        if not self.base or not self.moving:
            raise ValueError("a design needs at least one piece per part")
        if set(self.grasps) != set(ROLES):
            raise ValueError(f"a design needs grasps for exactly {ROLES}, got {sorted(self.grasps)}")
        for name, (role, _) in self.keypoints.items():
            if role not in ROLES:
                raise ValueError(f"keypoint {name!r} has role {role!r}, expected one of {ROLES}")

    def pieces(self, role: str) -> list[Piece]:
        return self.base if role == "base" else self.moving

    def vertices_at_rest(self) -> np.ndarray:
        """All vertices in the root frame at q = 0 (for spawn height and extents)."""
        moving = [p.mesh.vertices + np.asarray(self.origin) for p in self.moving]
        return np.vstack([p.mesh.vertices for p in self.base] + moving)
