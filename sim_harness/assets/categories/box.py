"""Box: a bottom and four walls, a rim along the top of the front wall, and a flat lid
hinged at the back. A hand pinches the front wall and its rim from above, one finger
inside the box."""

from __future__ import annotations

import numpy as np

from ..design import Design
from ..geometry import Piece, box, pick_color_pair
from . import register
from .hinged_lid import LidShape, accent, hinge_barrel, hinged_lid_design, lid_plate, ridge_grasp

PALETTE = [
    (0.65, 0.45, 0.25, 1.0),
    (0.80, 0.15, 0.15, 1.0),
    (0.15, 0.45, 0.75, 1.0),
    (0.90, 0.85, 0.75, 1.0),
    (0.20, 0.55, 0.35, 1.0),
    (0.35, 0.25, 0.20, 1.0),
    (0.95, 0.65, 0.10, 1.0),
]


@register("box", "revolute")
def generate(rng: np.random.Generator) -> Design:
    depth = float(rng.uniform(0.10, 0.22))
    width = float(rng.uniform(0.12, 0.30))
    height = float(rng.uniform(0.05, 0.12))
    wall = float(rng.uniform(0.008, 0.014))
    rim_depth = float(rng.uniform(0.012, 0.018))
    rim_thickness = float(rng.uniform(0.012, 0.016))
    lid = LidShape(
        depth=depth,
        width=width,
        thickness=float(rng.uniform(0.012, 0.018)),
        hinge_height=height,
        upper=float(rng.uniform(1.6, 2.2)),
    )
    base_rgba, lid_rgba = pick_color_pair(rng, PALETTE)
    inner = height - wall
    base = [
        Piece(box((depth, width, wall), (depth / 2, 0.0, wall / 2)), base_rgba, "bottom"),
        Piece(box((wall, width, inner), (wall / 2, 0.0, wall + inner / 2)), base_rgba, "wall_back"),
        Piece(box((wall, width, inner), (depth - wall / 2, 0.0, wall + inner / 2)), base_rgba, "wall_front"),
        Piece(
            box((depth - 2 * wall, wall, inner), (depth / 2, -width / 2 + wall / 2, wall + inner / 2)),
            base_rgba,
            "wall_right",
        ),
        Piece(
            box((depth - 2 * wall, wall, inner), (depth / 2, width / 2 - wall / 2, wall + inner / 2)),
            base_rgba,
            "wall_left",
        ),
        Piece(
            box((rim_depth, width * 0.6, rim_thickness), (depth + rim_depth / 2, 0.0, height - rim_thickness / 2)),
            accent(base_rgba),
            "rim",
        ),
        hinge_barrel(width * 0.5, 0.005, height, accent(base_rgba)),
    ]
    base_grasp = ridge_grasp((depth + (rim_depth - wall) / 2, 0.0, height - rim_thickness / 2), wall + rim_depth)
    lid_pieces = [lid_plate(lid, lid_rgba)]
    if rng.random() < 0.5:  # a handle strip along the front edge of the lid
        lid_pieces.append(
            Piece(
                box((0.012, width * 0.4, 0.004), (depth - 0.006, 0.0, lid.thickness + 0.002)),
                accent(lid_rgba),
                "handle",
            )
        )
    return hinged_lid_design(
        lid, base, lid_pieces, base_grasp, (depth + rim_depth, 0.0, height - rim_thickness / 2), ("base", "lid")
    )
