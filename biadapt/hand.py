"""The hand both sides plan with: the Franka Panda hand's dimensions (franka_description),
which the harness builds its flying grippers from and the client's feasibility check sweeps
through the observed cloud, and the straight-in approach the action primitive moves it along.

Frames: the palm (flange) frame of ``biadapt.tasks``: x forward, y the finger axis, z up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FINGER_BASE = 0.0584  # flange to the fingers' base, along x
TCP_OFFSET = 0.1034  # flange to the fingertip centre, along x
FINGER_STROKE = 0.04  # per finger
PALM_HALF = (0.029, 0.102, 0.032)  # half extents of the palm box (x, y, z)
FINGER_HALF = (0.025, 0.006, 0.010)  # half extents of one finger box
PAD_PAST_TCP = 0.005  # the finger pads end this far in front of the fingertip centre


@dataclass(frozen=True)
class Approach:
    """The straight-in approach: the fingertip centre starts ``standoff`` behind the contact
    point along the hand's x and ends ``insertion`` past it; a touch before the last
    ``contact_margin`` is an early contact (the primitive's guard ends the trial)."""

    standoff: float = 0.10
    contact_margin: float = 0.025
    insertion: float = 0.012


def hand_boxes(opening: float = FINGER_STROKE) -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre, half extents) of the palm box and the two finger boxes in the palm frame, each
    finger ``opening`` metres from closed (the harness's collision shapes)."""
    finger_x = TCP_OFFSET + PAD_PAST_TCP - FINGER_HALF[0]
    return [
        (np.array([PALM_HALF[0], 0.0, 0.0]), np.array(PALM_HALF)),
        *((np.array([finger_x, sign * (opening + FINGER_HALF[1]), 0.0]), np.array(FINGER_HALF)) for sign in (1, -1)),
    ]
