"""Scissors: long thin blades, short handles close to the pivot."""

from __future__ import annotations

import numpy as np

from ..design import Design
from ..geometry import pick_color, pick_color_pair
from . import register
from .pivot_tool import PivotToolShape, pivot_tool_design

HANDLE_PALETTE = [
    (0.85, 0.15, 0.12, 1.0),
    (0.10, 0.35, 0.85, 1.0),
    (0.15, 0.65, 0.25, 1.0),
    (0.95, 0.55, 0.05, 1.0),
    (0.10, 0.10, 0.12, 1.0),
    (0.60, 0.20, 0.70, 1.0),
]
STEEL = [(0.78, 0.80, 0.84, 1.0)]
DARK_STEEL = [(0.52, 0.55, 0.60, 1.0)]


@register("scissors", "revolute")
def generate(rng: np.random.Generator) -> Design:
    layer = float(rng.uniform(0.008, 0.011))
    shape = PivotToolShape(
        layer=layer,
        blade_length=float(rng.uniform(0.06, 0.12)),
        blade_width=float(rng.uniform(0.014, 0.022)),
        tip_width=float(rng.uniform(0.003, 0.008)),
        pivot_radius=float(rng.uniform(0.007, 0.010)),
        neck_length=float(rng.uniform(0.02, 0.035)),
        handle_offset=float(rng.uniform(0.024, 0.034)),
        handle_length=float(rng.uniform(0.07, 0.095)),
        handle_width=float(rng.uniform(0.016, 0.024)),
        handle_splay=float(rng.uniform(0.0, 0.012)),
        upper=float(rng.uniform(0.8, 1.2)),
        sleeve=False,
    )
    handles = pick_color_pair(rng, HANDLE_PALETTE)
    blades = (pick_color(rng, STEEL, 0.03), pick_color(rng, DARK_STEEL, 0.03))
    return pivot_tool_design(shape, blades, handles, ("blade_lower", "blade_upper"))
