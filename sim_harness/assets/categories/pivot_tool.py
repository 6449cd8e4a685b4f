"""Two halves crossing at a vertical pivot, lying flat: the shared shape of scissors and
pliers. Each half is a blade/jaw in front of the pivot and a handle behind it.

Layout at q = 0 (root frame = pivot at ground level): blades point along +x, stacked
(base half below, moving half above); the base handle lies on the +y side, the moving
handle on the -y side, both standing on the ground at full height so fingertips reach
them from above. q > 0 turns the moving half counter-clockwise: blades and handles spread.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..asset import Grasp
from ..design import Design
from ..geometry import RGBA, Piece, bar, cylinder_z, hull, shade

GRIP_FAR, GRIP_NEAR = 0.9, 0.25  # grasp positions along the handles (start = 0, end = 1)


@dataclass(frozen=True)
class PivotToolShape:
    layer: float  # thickness of one half's blade layer (m); the handles are 2 x layer tall
    blade_length: float  # pivot to tip
    blade_width: float  # at the pivot
    tip_width: float
    pivot_radius: float
    neck_length: float  # pivot to handle start, along -x
    handle_offset: float  # |y| of the handle centre line
    handle_length: float
    handle_width: float
    handle_splay: float  # extra |y| the handle gains over its length
    upper: float  # joint upper limit (rad)
    sleeve: bool  # a grip sleeve over the handle (pliers) instead of a plain handle


def _half(
    shape: PivotToolShape, side: float, z0: float, grip_at: float, blade_rgba: RGBA, handle_rgba: RGBA
) -> tuple[list[Piece], np.ndarray, np.ndarray, np.ndarray]:
    """Pieces of one half; ``side`` = +1 (handle at +y) or -1; the grasp point sits
    ``grip_at`` of the way from the handle's start to its end. Returns the pieces, the
    handle grasp point, the handle's outward normal in xy and the blade tip."""
    s = shape
    z1, top = z0 + s.layer, 2 * s.layer
    w, tw, length = s.blade_width / 2, s.tip_width / 2, s.blade_length
    blade = hull(
        [
            [x, y, z]
            for x, y in ((-s.pivot_radius, -w), (-s.pivot_radius, w), (length, -tw), (length, tw))
            for z in (z0, z1)
        ]
    )
    pieces = [
        Piece(blade, blade_rgba, "blade"),
        Piece(cylinder_z(s.pivot_radius, z0, z1), shade(blade_rgba, 0.8), "pivot"),
    ]
    start = np.array([-s.neck_length, side * s.handle_offset])
    end = start + np.array([-s.handle_length, side * s.handle_splay])
    pieces.append(Piece(bar((0.0, 0.0), tuple(start), min(s.blade_width, s.handle_width), z0, z1), blade_rgba, "neck"))
    if s.sleeve:
        cut = start + 0.25 * (end - start)
        pieces.append(
            Piece(bar(tuple(start), tuple(cut), s.handle_width * 0.8, 0.0, top * 0.85), handle_rgba, "handle")
        )
        pieces.append(Piece(bar(tuple(cut), tuple(end), s.handle_width, 0.0, top), shade(handle_rgba, 0.6), "grip"))
    else:
        pieces.append(Piece(bar(tuple(start), tuple(end), s.handle_width, 0.0, top), handle_rgba, "handle"))
    grip_center = start + grip_at * (end - start)
    direction = (end - start) / np.linalg.norm(end - start)
    outward = np.array([-direction[1], direction[0]])
    outward = outward if outward[1] * side > 0 else -outward
    point = np.array([grip_center[0], grip_center[1], top / 2])
    tip = np.array([length, 0.0, (z0 + z1) / 2])
    return pieces, point, outward, tip


def pivot_tool_design(
    shape: PivotToolShape, blade_rgba: tuple[RGBA, RGBA], handle_rgba: tuple[RGBA, RGBA], names: tuple[str, str]
) -> Design:
    """Build a two-half pivot tool; colours and link names are (base, moving)."""
    # One grip near the base handle's end, the other near the moving handle's start: two
    # top-down palms (0.204 m across the handles, 0.064 m along them) then sit side by side
    # along the tool instead of on top of each other.
    base, base_grip, base_out, base_tip = _half(shape, +1.0, 0.0, GRIP_FAR, blade_rgba[0], handle_rgba[0])
    moving, moving_grip, moving_out, moving_tip = _half(
        shape, -1.0, shape.layer, GRIP_NEAR, blade_rgba[1], handle_rgba[1]
    )
    down = (0.0, 0.0, -1.0)
    # Base moving away from the moving handle (+y) or the moving handle moving further
    # out (-y) both open the tool: finger axes point outward.
    grasps = {
        "base": Grasp(base_grip, down, (base_out[0], base_out[1], 0.0), shape.handle_width),
        "moving": Grasp(moving_grip, down, (moving_out[0], moving_out[1], 0.0), shape.handle_width),
    }
    keypoints = {
        "pivot": ("base", (0.0, 0.0, shape.layer)),
        "base_tip": ("base", tuple(base_tip)),
        "moving_tip": ("moving", tuple(moving_tip)),
        "base_grip": ("base", tuple(base_grip)),
        "moving_grip": ("moving", tuple(moving_grip)),
    }
    return Design(
        base_link=names[0],
        moving_link=names[1],
        base=base,
        moving=moving,
        joint_type="revolute",
        axis=(0.0, 0.0, 1.0),
        origin=(0.0, 0.0, 0.0),
        lower=0.0,
        upper=shape.upper,
        keypoints=keypoints,
        grasps=grasps,
    )
