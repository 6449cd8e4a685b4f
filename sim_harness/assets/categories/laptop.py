"""Laptop: a thin base on short feet, keyboard and touchpad, a lid with a screen on its
inner face, and a palm-rest ridge on the base in front of the lid that a hand pinches from
above (a hand approaching the base's front edge horizontally would need its 0.204 m palm
below the ground)."""

from __future__ import annotations

import numpy as np

from ..design import Design
from ..geometry import Piece, box, pick_color, pick_color_pair
from . import register
from .hinged_lid import LidShape, accent, hinge_barrel, hinged_lid_design, lid_plate, ridge_grasp

SHELL_PALETTE = [
    (0.70, 0.72, 0.75, 1.0),
    (0.15, 0.15, 0.17, 1.0),
    (0.85, 0.80, 0.70, 1.0),
    (0.25, 0.30, 0.45, 1.0),
    (0.55, 0.20, 0.25, 1.0),
    (0.35, 0.45, 0.40, 1.0),
]
SCREEN = [(0.05, 0.07, 0.12, 1.0)]


@register("laptop", "revolute")
def generate(rng: np.random.Generator) -> Design:
    depth = float(rng.uniform(0.16, 0.24))
    width = float(rng.uniform(0.22, 0.36))
    feet = float(rng.uniform(0.012, 0.015))
    slab = float(rng.uniform(0.015, 0.022))
    top = feet + slab
    lid = LidShape(
        depth=depth,
        width=width,
        thickness=float(rng.uniform(0.012, 0.016)),
        hinge_height=top,
        upper=float(rng.uniform(1.6, 2.2)),
    )
    base_rgba, lid_rgba = pick_color_pair(rng, SHELL_PALETTE)
    lip = float(rng.uniform(0.025, 0.035))  # the base reaches this far in front of the lid
    ridge_depth, ridge_height = float(rng.uniform(0.010, 0.014)), float(rng.uniform(0.012, 0.016))
    base_depth = depth + lip
    base = [
        Piece(box((base_depth, width, slab), (base_depth / 2, 0.0, feet + slab / 2)), base_rgba, "base"),
        Piece(
            box((ridge_depth, width * 0.7, ridge_height), (depth + lip / 2, 0.0, top + ridge_height / 2)),
            accent(base_rgba),
            "ridge",
        ),
    ]
    inset = 0.02
    for fx in (inset, base_depth - inset):
        for fy in (-width / 2 + inset, width / 2 - inset):
            base.append(
                Piece(box((0.016, 0.016, feet + 0.001), (fx, fy, (feet + 0.001) / 2)), accent(base_rgba), "foot")
            )
    keys_depth = depth * float(rng.uniform(0.38, 0.5))
    base.append(
        Piece(
            box((keys_depth, width * 0.85, 0.002), (0.02 + keys_depth / 2, 0.0, top - 0.0008)),
            accent(base_rgba),
            "keyboard",
        )
    )
    pad = float(rng.uniform(0.05, 0.08))
    base.append(
        Piece(
            box((pad * 0.65, pad, 0.002), (depth - 0.015 - pad * 0.33, 0.0, top - 0.0008)),
            accent(base_rgba),
            "touchpad",
        )
    )
    base.append(hinge_barrel(width * 0.8, 0.005, top, accent(base_rgba)))
    lid_pieces = [
        lid_plate(lid, lid_rgba),
        Piece(
            box((depth - 0.03, width - 0.03, 0.002), (depth / 2, 0.0, 0.0008)), pick_color(rng, SCREEN, 0.03), "screen"
        ),
    ]
    base_grasp = ridge_grasp((depth + lip / 2, 0.0, top + 0.55 * ridge_height), ridge_depth)
    return hinged_lid_design(lid, base, lid_pieces, base_grasp, (base_depth, 0.0, feet + slab / 2), ("base", "lid"))
