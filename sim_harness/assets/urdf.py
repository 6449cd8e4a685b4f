"""Write a ``Design`` as URDF + one convex .obj per piece (used as collision and visual).

Output is byte-deterministic: fixed float formatting, pieces in design order, no
timestamps.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .design import Design
from .geometry import Piece

MESH_DIR = "meshes"


def _fmt(values) -> str:
    return " ".join(f"{float(v):.6f}" for v in np.asarray(values, dtype=float).reshape(-1))


def link_inertia(pieces: list[Piece], density: float | list[float]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and 3x3 inertia (about the COM) of the union of pieces (one
    density for all, or one per piece)."""
    densities = np.broadcast_to(np.asarray(density, dtype=float), (len(pieces),))
    masses = np.array([p.mesh.volume * d for p, d in zip(pieces, densities, strict=True)])
    centers = np.array([p.mesh.center_mass for p in pieces])
    mass = float(masses.sum())
    com = (masses[:, None] * centers).sum(axis=0) / mass
    inertia = np.zeros((3, 3))
    for piece, rho, m, c in zip(pieces, densities, masses, centers, strict=True):
        d = c - com
        # trimesh's moment_inertia is for unit density, about the piece's own COM.
        inertia += piece.mesh.moment_inertia * rho + m * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def _link_xml(name: str, pieces: list[Piece], density: float) -> str:
    mass, com, inertia = link_inertia(pieces, density)
    lines = [f"  <link name={quoteattr(name)}>"]
    lines.append("    <inertial>")
    lines.append(f'      <origin xyz="{_fmt(com)}" rpy="0 0 0"/>')
    lines.append(f'      <mass value="{mass:.6f}"/>')
    i = inertia
    lines.append(
        f'      <inertia ixx="{i[0, 0]:.9f}" ixy="{i[0, 1]:.9f}" ixz="{i[0, 2]:.9f}" '
        f'iyy="{i[1, 1]:.9f}" iyz="{i[1, 2]:.9f}" izz="{i[2, 2]:.9f}"/>'
    )
    lines.append("    </inertial>")
    for k, piece in enumerate(pieces):
        mesh = f"{MESH_DIR}/{name}_{k:02d}.obj"
        lines.append(f"    <visual name={quoteattr(f'{name}_{piece.tag}_{k:02d}')}>")
        lines.append('      <origin xyz="0 0 0" rpy="0 0 0"/>')
        lines.append(f'      <geometry><mesh filename="{mesh}"/></geometry>')
        lines.append(f'      <material name="{name}_{k:02d}"><color rgba="{_fmt(piece.rgba)}"/></material>')
        lines.append("    </visual>")
        lines.append("    <collision>")
        lines.append('      <origin xyz="0 0 0" rpy="0 0 0"/>')
        lines.append(f'      <geometry><mesh filename="{mesh}"/></geometry>')
        lines.append("    </collision>")
    lines.append("  </link>")
    return "\n".join(lines)


def write_urdf(
    design: Design, directory: Path, robot_name: str, density: float, friction: float, damping: float
) -> Path:
    """Write meshes and ``object.urdf`` into ``directory``; return the URDF path."""
    (directory / MESH_DIR).mkdir(parents=True, exist_ok=True)
    for name, pieces in ((design.base_link, design.base), (design.moving_link, design.moving)):
        for k, piece in enumerate(pieces):
            piece.mesh.export(directory / MESH_DIR / f"{name}_{k:02d}.obj", file_type="obj", include_normals=False)
    limit_effort = 100.0
    joint = "\n".join(
        [
            f'  <joint name="{design.moving_link}_joint" type="{design.joint_type}">',
            f'    <parent link="{design.base_link}"/>',
            f'    <child link="{design.moving_link}"/>',
            f'    <origin xyz="{_fmt(design.origin)}" rpy="0 0 0"/>',
            f'    <axis xyz="{_fmt(design.axis)}"/>',
            f'    <limit lower="{design.lower:.6f}" upper="{design.upper:.6f}" effort="{limit_effort}" velocity="10"/>',
            f'    <dynamics damping="{damping:.6f}" friction="{friction:.6f}"/>',
            "  </joint>",
        ]
    )
    text = "\n".join(
        [
            '<?xml version="1.0"?>',
            f"<robot name={quoteattr(robot_name)}>",
            _link_xml(design.base_link, design.base, density),
            _link_xml(design.moving_link, design.moving, density),
            joint,
            "</robot>",
            "",
        ]
    )
    path = directory / "object.urdf"
    path.write_text(text)
    return path
