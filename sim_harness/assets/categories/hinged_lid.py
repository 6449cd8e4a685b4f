"""A base with a lid hinged along its back top edge: the shared shape of laptops and boxes.

Root frame: back edge of the base, centred in y, at ground level; the base extends along
+x (depth) and the lid, folded shut at q = 0, lies on top of it. The hinge runs along y
at the base's top back edge with axis -y, so q > 0 lifts the lid's front edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..asset import Grasp
from ..design import Design, as_xyz
from ..geometry import RGBA, Piece, box, extrude_x, polygon_yz, shade, transform


@dataclass(frozen=True)
class LidShape:
    depth: float  # along x, from the hinge to the front edge
    width: float  # along y
    thickness: float  # the front edge a gripper holds (1-2 cm)
    hinge_height: float  # z of the hinge above the ground (top of the base)
    upper: float  # joint upper limit (rad)


def hinge_barrel(width: float, radius: float, height: float, rgba: RGBA) -> Piece:
    """A 12-sided barrel along y at the hinge line (x = 0, z = height)."""
    along_x = extrude_x(polygon_yz(12, radius), -width / 2, width / 2)
    turn = np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, height], [0, 0, 0, 1]], dtype=float)
    return Piece(transform(along_x, turn), rgba, "hinge")


def hinged_lid_design(
    lid: LidShape,
    base: list[Piece],
    lid_pieces: list[Piece],
    base_grasp: Grasp,
    base_tip: tuple[float, float, float],
    names: tuple[str, str],
) -> Design:
    """Assemble a design from the base pieces (root frame) and the lid pieces (lid frame:
    hinge line at the origin, lid along +x, its bottom face at z = 0)."""
    front = lid.depth
    lid_grip = (front - 0.008, 0.0, lid.thickness / 2)
    grasps = {
        "base": base_grasp,
        # Into the free edge along the lid plane; pulling along the lid normal opens it.
        "moving": Grasp(lid_grip, (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0), lid.thickness),
    }
    keypoints = {
        "pivot": ("base", (0.0, 0.0, lid.hinge_height)),
        "base_tip": ("base", base_tip),
        "moving_tip": ("moving", (front, 0.0, lid.thickness / 2)),
        "base_grip": ("base", as_xyz(base_grasp.point)),
        "moving_grip": ("moving", lid_grip),
    }
    return Design(
        base_link=names[0],
        moving_link=names[1],
        base=base,
        moving=lid_pieces,
        joint_type="revolute",
        axis=(0.0, -1.0, 0.0),
        origin=(0.0, 0.0, lid.hinge_height),
        lower=0.0,
        upper=lid.upper,
        keypoints=keypoints,
        grasps=grasps,
    )


def ridge_grasp(point: tuple[float, float, float], width: float) -> Grasp:
    """A top-down grasp of a ridge along y on the base, fingers closing front-back. With
    the lid held, moving the base forward (+x, away from the hinge) raises the lid."""
    return Grasp(point, (0.0, 0.0, -1.0), (1.0, 0.0, 0.0), width)


def lid_plate(lid: LidShape, rgba: RGBA, tag: str = "lid") -> Piece:
    return Piece(box((lid.depth, lid.width, lid.thickness), (lid.depth / 2, 0.0, lid.thickness / 2)), rgba, tag)


def accent(rgba: RGBA) -> RGBA:
    return shade(rgba, 0.55)
