"""Read a real PartNet-Mobility folder (``mobility.urdf`` + ``textured_objs/`` and, when
present, ``semantics.txt``) into the same ``ObjectAsset`` metadata as the procedural
objects, so every consumer can use either.

The chosen movable joint defines the parts: base = its parent link, moving = its child.
PartNet has no keypoints or grasps, so they are derived from the parts' geometry:
tips/ends are the vertices farthest from (revolute) or along (prismatic) the joint axis,
grips sit between each tip and the part's centre, grasps come from above.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import trimesh

from .asset import Grasp, JointInfo, Keypoint, ObjectAsset, SurfaceFriction
from .physics import PART_DENSITY, CategoryPhysics

JOINT_TYPES = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}
DEFAULT_PHYSICS = CategoryPhysics(joint_friction=0.6, joint_damping=5.0)
MAX_WIDTH = 0.08  # Panda hand opening


def _vec(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


def _origin(element) -> np.ndarray:
    """4x4 transform of a URDF <origin> (xyz + rpy, fixed-axis XYZ)."""
    origin = element.find("origin") if element is not None else None
    xyz = _vec(origin.get("xyz") if origin is not None else None, "0 0 0")
    rpy = _vec(origin.get("rpy") if origin is not None else None, "0 0 0")
    matrix = trimesh.transformations.euler_matrix(*rpy, axes="sxyz")
    matrix[:3, 3] = xyz
    return matrix


def _semantics(folder: Path) -> dict[str, str]:
    path = folder / "semantics.txt"
    if not path.is_file():
        return {}
    labels = {}
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 3:
            labels[parts[0]] = parts[2]
    return labels


def _link_vertices(link, folder: Path) -> np.ndarray:
    """Vertices of a link's meshes in the link frame (visuals, else collisions)."""
    chunks = []
    for tag in ("visual", "collision"):
        for element in link.findall(tag):
            mesh = element.find("geometry/mesh")
            if mesh is None:
                continue
            loaded = trimesh.load(folder / mesh.get("filename"), force="mesh")
            chunks.append(trimesh.transform_points(loaded.vertices, _origin(element)))
        if chunks:
            break
    if not chunks:
        raise ValueError(f"link {link.get('name')!r} has no mesh geometry")
    return np.vstack(chunks)


def load_partnet(folder: str | Path, category: str, index: int = 0, joint_type: str | None = None, part_label: str | None = None, physics: CategoryPhysics = DEFAULT_PHYSICS) -> ObjectAsset:
    """Metadata for one PartNet-Mobility object; picks the first movable joint of
    ``joint_type`` (and whose child has semantic label ``part_label``, if given)."""
    folder = Path(folder).resolve()
    urdf = folder / "mobility.urdf"
    if not urdf.is_file():
        raise FileNotFoundError(f"no mobility.urdf in {folder}")
    robot = ET.parse(urdf).getroot()
    links = {link.get("name"): link for link in robot.findall("link")}
    joints = robot.findall("joint")
    labels = _semantics(folder)
    candidates = [
        j for j in joints
        if j.get("type") in JOINT_TYPES
        and (joint_type is None or JOINT_TYPES[j.get("type")] == joint_type)
        and (part_label is None or labels.get(j.find("child").get("link")) == part_label)
    ]
    if not candidates:
        raise ValueError(f"{urdf}: no movable joint of type {joint_type or 'any'} with part label {part_label or 'any'}")
    joint = candidates[0]
    base_name, moving_name = joint.find("parent").get("link"), joint.find("child").get("link")

    # Link poses in the root frame at q = 0, following the joint origins.
    parent_of = {j.find("child").get("link"): j for j in joints}
    def root_pose(name: str) -> np.ndarray:
        j = parent_of.get(name)
        return np.eye(4) if j is None else root_pose(j.find("parent").get("link")) @ _origin(j)

    joint_tf = _origin(joint)
    axis = _vec(joint.find("axis").get("xyz") if joint.find("axis") is not None else None, "1 0 0")
    axis = joint_tf[:3, :3] @ (axis / np.linalg.norm(axis))  # into the base link's frame
    origin = joint_tf[:3, 3]
    limit = joint.find("limit")
    kind = JOINT_TYPES[joint.get("type")]
    lower = float(limit.get("lower", 0.0)) if limit is not None else 0.0
    upper = float(limit.get("upper", 2 * np.pi)) if limit is not None else 2 * np.pi

    base_v = _link_vertices(links[base_name], folder)
    moving_v = _link_vertices(links[moving_name], folder)  # child frame
    moving_in_base = trimesh.transform_points(moving_v, joint_tf)
    all_root = np.vstack([trimesh.transform_points(base_v, root_pose(base_name)), trimesh.transform_points(moving_v, root_pose(moving_name))])

    def farthest(vertices: np.ndarray, score: np.ndarray) -> np.ndarray:
        return vertices[int(np.argmax(score))]

    rel_b, rel_m = base_v - origin, moving_in_base - origin
    if kind == "revolute":
        radial = lambda rel: np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)  # noqa: E731
        base_tip, moving_tip = farthest(base_v, radial(rel_b)), farthest(moving_in_base, radial(rel_m))
        names = ("pivot", "base_tip", "moving_tip", "base_grip", "moving_grip")
    else:
        base_tip, moving_tip = farthest(base_v, -(rel_b @ axis)), farthest(moving_in_base, rel_m @ axis)
        names = ("joint", "body_end", "cap_end", "body_grip", "cap_grip")
    base_grip = (base_tip + base_v.mean(axis=0)) / 2
    moving_grip = (moving_tip + moving_in_base.mean(axis=0)) / 2
    to_child = np.linalg.inv(joint_tf)
    child = lambda p: trimesh.transform_points(p[None], to_child)[0]  # noqa: E731

    def grasp(point_base: np.ndarray, vertices_base: np.ndarray, frame: np.ndarray) -> Grasp:
        across = np.cross([0.0, 0.0, 1.0], axis) if kind == "prismatic" else (point_base - origin) - ((point_base - origin) @ axis) * axis
        across[2] = 0.0
        across = across / np.linalg.norm(across) if np.linalg.norm(across) > 1e-9 else np.array([0.0, 1.0, 0.0])
        near = vertices_base[np.linalg.norm(vertices_base[:, :2] - point_base[:2], axis=1) < 0.02]
        width = float(np.ptp(near @ across)) if len(near) > 1 else MAX_WIDTH
        rot = frame[:3, :3]
        return Grasp(trimesh.transform_points(point_base[None], frame)[0], rot @ [0.0, 0.0, -1.0], rot @ across, min(width, MAX_WIDTH))

    keypoints = dict(zip(names, [
        Keypoint(base_name, origin), Keypoint(base_name, base_tip), Keypoint(moving_name, child(moving_tip)),
        Keypoint(base_name, base_grip), Keypoint(moving_name, child(moving_grip)),
    ]))
    mass = sum(float(l.find("inertial/mass").get("value")) for l in links.values() if l.find("inertial/mass") is not None) or PART_DENSITY * sum(trimesh.convex.convex_hull(v).volume for v in (base_v, moving_v))
    size = lambda v: [round(float(x), 6) for x in np.ptp(v, axis=0)]  # noqa: E731
    return ObjectAsset(
        instance_id=f"{category}-{folder.name}",
        category=category,
        index=index,
        urdf_path=str(urdf),
        base_link=base_name,
        moving_link=moving_name,
        joint=JointInfo(joint.get("name"), kind, axis, origin, lower, upper, physics.joint_friction, physics.joint_damping),
        keypoints=keypoints,
        grasps={"base": grasp(base_grip, base_v, np.eye(4)), "moving": grasp(moving_grip, moving_in_base, to_child)},
        spawn_height=round(float(-all_root[:, 2].min()), 6),
        mass=round(mass, 6),
        friction=SurfaceFriction(physics.static_friction, physics.dynamic_friction),
        colors={},
        extents={"object": size(all_root), "base": size(base_v), "moving": size(moving_v)},
    )
