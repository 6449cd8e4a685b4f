"""Convex building blocks for procedural objects.

Every primitive returns one convex ``trimesh.Trimesh``: the URDF uses each piece both as a
convex collision shape (PhysX needs convex pieces) and as a coloured visual mesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

RGBA = tuple[float, float, float, float]


@dataclass(frozen=True)
class Piece:
    """One convex piece of a link; ``tag`` names its role (e.g. ``handle``, ``cap``)."""

    mesh: trimesh.Trimesh
    rgba: RGBA
    tag: str


def box(size: tuple[float, float, float], center: tuple[float, float, float], yaw: float = 0.0) -> trimesh.Trimesh:
    """Axis-aligned box of ``size``, rotated by ``yaw`` about z, centred at ``center``."""
    mesh = trimesh.creation.box(extents=np.asarray(size, dtype=float))
    if yaw:
        mesh.apply_transform(trimesh.transformations.rotation_matrix(yaw, [0, 0, 1]))
    mesh.apply_translation(center)
    return mesh


def bar(start: tuple[float, float], end: tuple[float, float], width: float, z0: float, z1: float) -> trimesh.Trimesh:
    """Flat bar in the xy-plane from ``start`` to ``end`` (its centre line), between z0 and z1."""
    a, b = np.asarray(start, float), np.asarray(end, float)
    delta = b - a
    length = float(np.linalg.norm(delta))
    if length <= 0:
        raise ValueError("bar needs distinct start and end points")
    center = (a + b) / 2
    yaw = float(np.arctan2(delta[1], delta[0]))
    return box((length, width, z1 - z0), (center[0], center[1], (z0 + z1) / 2), yaw)


def polygon_yz(n_sides: int, apothem: float, center_yz: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(n, 2) vertices of a regular n-gon in the yz-plane with one flat side facing -z,
    so a prism built on it lies still on the ground instead of rolling."""
    if n_sides < 3 or apothem <= 0:
        raise ValueError(f"polygon needs >= 3 sides and a positive apothem, got {n_sides}, {apothem}")
    radius = apothem / np.cos(np.pi / n_sides)
    angles = -np.pi / 2 + np.pi / n_sides + 2 * np.pi * np.arange(n_sides) / n_sides
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles)]) + np.asarray(center_yz, float)


@dataclass(frozen=True)
class Section:
    """Cross-section of a stick lying along x: a regular polygon (4 sides = a square) with a
    flat bottom, stretched along y by ``y_scale``; centred on the x axis."""

    sides: int
    apothem: float
    y_scale: float = 1.0

    def polygon(self, scale: float = 1.0) -> np.ndarray:
        poly = polygon_yz(self.sides, self.apothem * scale)
        return poly * np.array([self.y_scale, 1.0])


def extrude_x(start: np.ndarray, x0: float, x1: float, end: np.ndarray | None = None) -> trimesh.Trimesh:
    """Prism (or frustum, when ``end`` differs) along x between two yz-polygons."""
    if x1 <= x0:
        raise ValueError(f"extrusion needs x1 > x0, got {x0}, {x1}")
    end = start if end is None else end
    points = np.vstack(
        [np.column_stack([np.full(len(start), x0), start]), np.column_stack([np.full(len(end), x1), end])]
    )
    return hull(points)


def cylinder_z(
    radius: float, z0: float, z1: float, center_xy: tuple[float, float] = (0.0, 0.0), n_sides: int = 16
) -> trimesh.Trimesh:
    """Polygonal cylinder with a vertical axis (pivot discs, rivets)."""
    angles = 2 * np.pi * np.arange(n_sides) / n_sides
    ring = np.column_stack([radius * np.cos(angles), radius * np.sin(angles)]) + np.asarray(center_xy, float)
    points = np.vstack([np.column_stack([ring, np.full(n_sides, z0)]), np.column_stack([ring, np.full(n_sides, z1)])])
    return hull(points)


def hull(points: np.ndarray | list[list[float]]) -> trimesh.Trimesh:
    """Convex hull of a point set, as a watertight mesh with outward normals."""
    mesh = trimesh.convex.convex_hull(np.asarray(points, dtype=float))
    if not mesh.is_volume:
        raise ValueError("degenerate convex piece (zero volume)")
    return mesh


def transform(mesh: trimesh.Trimesh, matrix: np.ndarray) -> trimesh.Trimesh:
    """A transformed copy (pieces are shared between designs, so never mutate in place)."""
    out = mesh.copy()
    out.apply_transform(matrix)
    return out


def shade(rgba: RGBA, factor: float) -> RGBA:
    """Darker (< 1) or lighter (> 1) version of a colour, for grips and accents."""
    r, g, b, a = rgba
    return (float(min(1.0, r * factor)), float(min(1.0, g * factor)), float(min(1.0, b * factor)), a)


def pick_color_pair(rng: np.random.Generator, palette: list[RGBA]) -> tuple[RGBA, RGBA]:
    """Two clearly different palette colours (base part, moving part), each jittered."""
    first = int(rng.integers(len(palette)))
    second = (first + 1 + int(rng.integers(len(palette) - 1))) % len(palette)
    return pick_color(rng, [palette[first]]), pick_color(rng, [palette[second]])


def pick_color(rng: np.random.Generator, palette: list[RGBA], jitter: float = 0.06) -> RGBA:
    """A palette colour with small per-instance variation."""
    base = np.asarray(palette[int(rng.integers(len(palette)))][:3])
    rgb = np.clip(base + rng.uniform(-jitter, jitter, 3), 0.02, 0.98)
    return (round(float(rgb[0]), 3), round(float(rgb[1]), 3), round(float(rgb[2]), 3), 1.0)


def polygon_width_y(polygon: np.ndarray, z: float) -> float:
    """Width along y of a convex yz-polygon cut at height ``z`` (the finger opening a
    prism needs when grasped across at that height)."""
    ys = []
    for (y0, z0), (y1, z1) in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        if (z0 - z) * (z1 - z) <= 0 and z0 != z1:
            ys.append(y0 + (z - z0) * (y1 - y0) / (z1 - z0))
    if len(ys) < 2:
        raise ValueError(f"height {z} does not cut the polygon")
    return float(max(ys) - min(ys))
