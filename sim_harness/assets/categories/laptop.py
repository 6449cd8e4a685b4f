"""Laptop: a thin base on short feet (so a finger fits under its front edge), keyboard
and touchpad, a lid with a screen on its inner face."""

from __future__ import annotations

import numpy as np

from ..asset import Grasp
from ..design import Design
from ..geometry import Piece, box, pick_color, pick_color_pair
from . import register
from .hinged_lid import LidShape, accent, hinge_barrel, hinged_lid_design, lid_plate

SHELL_PALETTE = [(0.70, 0.72, 0.75, 1.0), (0.15, 0.15, 0.17, 1.0), (0.85, 0.80, 0.70, 1.0), (0.25, 0.30, 0.45, 1.0), (0.55, 0.20, 0.25, 1.0), (0.35, 0.45, 0.40, 1.0)]
SCREEN = [(0.05, 0.07, 0.12, 1.0)]


@register("laptop", "revolute")
def generate(rng: np.random.Generator) -> Design:
    depth = float(rng.uniform(0.16, 0.24))
    width = float(rng.uniform(0.22, 0.36))
    feet = float(rng.uniform(0.012, 0.015))
    slab = float(rng.uniform(0.015, 0.022))
    top = feet + slab
    lid = LidShape(depth=depth, width=width, thickness=float(rng.uniform(0.012, 0.016)), hinge_height=top, upper=float(rng.uniform(1.6, 2.2)))
    base_rgba, lid_rgba = pick_color_pair(rng, SHELL_PALETTE)
    base = [Piece(box((depth, width, slab), (depth / 2, 0.0, feet + slab / 2)), base_rgba, "base")]
    inset = 0.02
    for fx in (inset, depth - inset):
        for fy in (-width / 2 + inset, width / 2 - inset):
            base.append(Piece(box((0.016, 0.016, feet + 0.001), (fx, fy, (feet + 0.001) / 2)), accent(base_rgba), "foot"))
    keys_depth = depth * float(rng.uniform(0.38, 0.5))
    base.append(Piece(box((keys_depth, width * 0.85, 0.002), (0.02 + keys_depth / 2, 0.0, top - 0.0008)), accent(base_rgba), "keyboard"))
    pad = float(rng.uniform(0.05, 0.08))
    base.append(Piece(box((pad * 0.65, pad, 0.002), (depth - 0.015 - pad * 0.33, 0.0, top - 0.0008)), accent(base_rgba), "touchpad"))
    base.append(hinge_barrel(width * 0.8, 0.005, top, accent(base_rgba)))
    lid_pieces = [
        lid_plate(lid, lid_rgba),
        Piece(box((depth - 0.03, width - 0.03, 0.002), (depth / 2, 0.0, 0.0008)), pick_color(rng, SCREEN, 0.03), "screen"),
    ]
    # Into the front edge along -x, fingers closing vertically across the slab (the lower
    # finger goes under it, between the feet); pulling the base down opens the lid.
    base_grasp = Grasp((depth - 0.008, 0.0, feet + slab / 2), (-1.0, 0.0, 0.0), (0.0, 0.0, -1.0), slab)
    return hinged_lid_design(lid, base, lid_pieces, base_grasp, (depth, 0.0, feet + slab / 2), ("base", "lid"))
