"""A body with a cap that slides off along +x: the shared shape of pens, markers and USB
sticks, lying on the ground on a flat face.

Root frame: on the stick's axis, at the plane where the cap's open end meets the body
at q = 0. The body (barrel, grip, tail) extends along -x; the part the cap covers (neck
and tip, or a connector) along +x inside the cap. q > 0 slides the cap off along +x.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..asset import Grasp
from ..design import Design
from ..geometry import RGBA, Piece, Section, box, extrude_x, polygon_width_y, shade


@dataclass(frozen=True)
class CappedStickShape:
    body: Section  # barrel and grip section
    cap: Section  # cap section (its bottom must not be below the body's supports)
    neck: Section  # covered by the cap at q = 0
    body_length: float  # barrel + grip, from x = 0 to -body_length
    grip_length: float  # darker grip zone at the front of the barrel (0: none)
    tail_length: float  # end piece behind the barrel
    tail_scale: float  # tail section relative to ``body`` (> 1: a ring the body rests on)
    neck_length: float
    tip_length: float  # tapered writing tip after the neck (0: none)
    cap_length: float
    cap_end_length: float  # tapered closed end of the cap
    clip: bool
    upper: float  # joint upper limit (m)


@dataclass(frozen=True)
class CappedStickColors:
    body: RGBA
    cap: RGBA
    neck: RGBA
    grip: RGBA


def capped_stick_design(shape: CappedStickShape, colors: CappedStickColors, names: tuple[str, str]) -> Design:
    s = shape
    body_poly = s.body.polygon()
    barrel_end = -s.body_length
    base = [Piece(extrude_x(body_poly, barrel_end, -s.grip_length), colors.body, "barrel")]
    if s.grip_length > 0:
        base.append(Piece(extrude_x(body_poly, -s.grip_length, 0.0), colors.grip, "grip"))
    tail = s.body.polygon(s.tail_scale)
    base.append(
        Piece(
            extrude_x(tail, barrel_end - s.tail_length, barrel_end, tail * 0.8 if s.tail_scale <= 1 else tail),
            shade(colors.cap, 0.9),
            "tail",
        )
    )
    neck_poly = s.neck.polygon()
    base.append(Piece(extrude_x(neck_poly, -0.001, s.neck_length), colors.neck, "neck"))
    if s.tip_length > 0:
        base.append(
            Piece(
                extrude_x(neck_poly, s.neck_length, s.neck_length + s.tip_length, neck_poly * 0.3),
                shade(colors.neck, 0.5),
                "tip",
            )
        )

    cap_poly = s.cap.polygon()
    cap_end = s.cap_length + s.cap_end_length
    moving = [
        Piece(extrude_x(cap_poly, 0.0, s.cap_length), colors.cap, "cap"),
        Piece(extrude_x(cap_poly, s.cap_length, cap_end, cap_poly * 0.7), shade(colors.cap, 0.8), "cap_end"),
    ]
    cap_top = float(cap_poly[:, 1].max())
    if s.clip:
        clip_len = 0.7 * s.cap_length
        moving.append(
            Piece(
                box((clip_len, 0.004, 0.003), (s.cap_length - clip_len / 2, 0.0, cap_top + 0.0015)),
                shade(colors.cap, 0.7),
                "clip",
            )
        )

    covered = s.neck_length + s.tip_length
    if covered >= s.cap_length:
        raise ValueError(f"cap ({s.cap_length:.3f} m) must cover the neck and tip ({covered:.3f} m)")
    down = (0.0, 0.0, -1.0)
    # Separation runs along approach x finger_axis: (0,0,-1) x (0,+-1,0) = (+-1,0,0).
    # The body grip sits well back on the barrel so that, once scaled, two top-down palms
    # (0.064 m long along the stick) stay apart even after capping closes the gap.
    body_grip = (0.75 * barrel_end, 0.0, 0.0)
    cap_grip = (0.6 * s.cap_length, 0.0, 0.0)
    grasps = {
        "base": Grasp(body_grip, down, (0.0, -1.0, 0.0), polygon_width_y(body_poly, 0.0)),
        "moving": Grasp(cap_grip, down, (0.0, 1.0, 0.0), polygon_width_y(cap_poly, 0.0)),
    }
    keypoints = {
        "joint": ("base", (0.0, 0.0, 0.0)),
        "cap_end": ("moving", (cap_end, 0.0, 0.0)),
        "body_end": ("base", (barrel_end - s.tail_length, 0.0, 0.0)),
        "cap_grip": ("moving", cap_grip),
        "body_grip": ("base", body_grip),
    }
    return Design(
        base_link=names[0],
        moving_link=names[1],
        base=base,
        moving=moving,
        joint_type="prismatic",
        axis=(1.0, 0.0, 0.0),
        origin=(0.0, 0.0, 0.0),
        lower=0.0,
        upper=s.upper,
        keypoints=keypoints,
        grasps=grasps,
    )
