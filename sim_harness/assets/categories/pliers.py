"""Pliers: short, wide jaws and long handles with rubber grip sleeves."""

from __future__ import annotations

import numpy as np

from ..design import Design
from ..geometry import pick_color, pick_color_pair
from . import register
from .pivot_tool import PivotToolShape, pivot_tool_design

SLEEVE_PALETTE = [
    (0.85, 0.10, 0.10, 1.0),
    (0.95, 0.75, 0.05, 1.0),
    (0.10, 0.30, 0.80, 1.0),
    (0.90, 0.40, 0.05, 1.0),
    (0.20, 0.55, 0.20, 1.0),
]
STEEL = [(0.45, 0.47, 0.50, 1.0)]
BRIGHT_STEEL = [(0.66, 0.68, 0.72, 1.0)]


@register("pliers", "revolute")
def generate(rng: np.random.Generator) -> Design:
    layer = float(rng.uniform(0.009, 0.013))
    shape = PivotToolShape(
        layer=layer,
        blade_length=float(rng.uniform(0.03, 0.055)),
        blade_width=float(rng.uniform(0.018, 0.026)),
        tip_width=float(rng.uniform(0.008, 0.014)),
        pivot_radius=float(rng.uniform(0.010, 0.014)),
        neck_length=float(rng.uniform(0.015, 0.03)),
        handle_offset=float(rng.uniform(0.022, 0.032)),
        handle_length=float(rng.uniform(0.08, 0.13)),
        handle_width=float(rng.uniform(0.016, 0.024)),
        handle_splay=float(rng.uniform(0.01, 0.03)),
        upper=float(rng.uniform(0.8, 1.1)),
        sleeve=True,
    )
    sleeves = pick_color_pair(rng, SLEEVE_PALETTE)
    jaws = (pick_color(rng, BRIGHT_STEEL, 0.03), pick_color(rng, STEEL, 0.03))
    return pivot_tool_design(shape, jaws, sleeves, ("jaw_lower", "jaw_upper"))
