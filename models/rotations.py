"""Torch versions of the 6D rotation representation and the geodesic distance.

They follow ``biadapt.rotations`` exactly (6D = the first two columns of R: gripper
forward and left axes; Gram-Schmidt recovers R with columns (a, b, a x b)) so the networks
and the harness agree on what an orientation means.
"""

from __future__ import annotations

import torch


def rot6d_to_matrix(d6: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) proper rotations (orthonormal, determinant +1)."""
    a = torch.nn.functional.normalize(d6[..., 0:3], dim=-1, eps=1e-8)
    b = d6[..., 3:6] - (a * d6[..., 3:6]).sum(-1, keepdim=True) * a
    b = torch.nn.functional.normalize(b, dim=-1, eps=1e-8)
    c = torch.cross(a, b, dim=-1)
    return torch.stack([a, b, c], dim=-1)


def matrix_to_rot6d(rotation: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 6): the first two columns, concatenated."""
    return torch.cat([rotation[..., :, 0], rotation[..., :, 1]], dim=-1)


def geodesic_distance(r1: torch.Tensor, r2: torch.Tensor) -> torch.Tensor:
    """Angle (radians, in [0, pi]) of the rotation taking ``r1`` to ``r2``; shape (...).

    Uses atan2(sin, cos) rather than acos so the value is exact at 0 and pi and the
    gradient stays finite near both ends (acos has infinite slope there).
    """
    m = r1.transpose(-1, -2) @ r2
    cos = (m.diagonal(dim1=-2, dim2=-1).sum(-1) - 1.0) / 2.0
    skew = torch.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], dim=-1)
    sin = torch.sqrt((skew * skew).sum(-1) + 1e-12) / 2.0
    return torch.atan2(sin, cos)
