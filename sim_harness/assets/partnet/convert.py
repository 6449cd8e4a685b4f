"""A read ``Mobility`` to a harness object: rest pose, scale, the task's joint and its
grasps, written as the converted URDF's text, an ``ObjectAsset`` and the ``partnet.json``
record (``Converted``); nothing touches the disk here (``registry`` writes)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from biadapt.tasks import get_task

from ..asset import Grasp, JointInfo, Keypoint, ObjectAsset, SurfaceFriction
from ..geometry import Piece
from ..physics import PART_DENSITY, physics_for
from ..scale import real_size
from ..urdf import link_inertia
from .grasps import MAX_WIDTH, fitting_tasks, opens_downwards, part_grasps, spins_in_place, unit
from .mobility import MOVABLE, MeshRef, Mobility, PartnetError, read_mobility
from .parts import PartGeometry, choose_joint, first_geometric_link, link_poses, part_geometry, tasks_of

# v3: closed end by the base, a press on a slab base; v4: caps held by physics.CAP_HOLDING_FORCE;
# v5: a lid's fingers centred on its collision hulls
LOADER_VERSION = "partnet-v5"
PREFIX = "partnet:"
LAY_DOWN_RATIO = 2.0  # taller than this times its width: laid on its side
# Physics conventions of the procedural category each real one resembles (physics.py), by
# the object's PartNet-Mobility category (meta.json's model_cat), else the import's category.
PHYSICS_LIKE = {
    "laptop": "laptop",
    "box": "box",
    "suitcase": "box",
    "stapler": "pliers",
    "scissors": "scissors",
    "pen": "pen",
    "bottle": "marker",
    "kettle": "marker",
    "kitchenpot": "marker",
}
# Real parts weigh what procedural ones do, PART_DENSITY times their material volume. The
# collision hulls are solid, so a hollow part (a box's body, a bottle, a suitcase's shell)
# would weigh its enclosed volume: each hull counts at most its surface times this wall
# thickness (a 4-5 mm wall of a real object at the harness's 2-2.5x scale), which leaves
# solid parts (laptop slabs, pens, staplers) at their hull volume.
WALL_THICKNESS = 0.01  # m


# ------------------------------------------------------------------------------ conversion
@dataclass
class Converted:
    asset: ObjectAsset
    urdf_text: str
    info: dict  # what partnet.json records: source, scale, joints, tasks


def _fmt(values) -> str:
    return " ".join(f"{float(v):.6f}" for v in np.asarray(values, dtype=float).reshape(-1))


def _rpy(matrix: np.ndarray) -> np.ndarray:
    return np.array(trimesh.transformations.euler_from_matrix(matrix, axes="sxyz"))


def _elements(
    tag: str, refs: list[tuple[MeshRef, np.ndarray]], frame: np.ndarray, scale: float, prefix: str
) -> list[str]:
    lines = []
    for k, (ref, transform) in enumerate(refs):
        local = np.linalg.inv(frame) @ transform
        name = f' name="{prefix}_{k:03d}"' if tag == "visual" else ""
        lines += [
            f"    <{tag}{name}>",
            f'      <origin xyz="{_fmt(local[:3, 3] * scale)}" rpy="{_fmt(_rpy(local))}"/>',
            f'      <geometry><mesh filename="{ref.filename}" scale="{_fmt(ref.scale * scale)}"/></geometry>',
            f"    </{tag}>",
        ]
    return lines


def _link_xml(name: str, part: PartGeometry, frame: np.ndarray, scale: float) -> tuple[str, float]:
    hulls = [
        Piece(h.copy().apply_transform(np.linalg.inv(frame)).apply_scale(scale), (1, 1, 1, 1), "hull")
        for h in part.hulls
    ]
    if not hulls:
        raise PartnetError(f"link {name!r}: no collision mesh with volume; the part needs collision geometry")
    walls = [PART_DENSITY * min(1.0, h.mesh.area * WALL_THICKNESS / h.mesh.volume) for h in hulls]  # see WALL_THICKNESS
    mass, com, inertia = link_inertia(hulls, walls)
    lines = [
        f'  <link name="{name}">',
        "    <inertial>",
        f'      <origin xyz="{_fmt(com)}" rpy="0 0 0"/>',
        f'      <mass value="{mass:.6f}"/>',
        f'      <inertia ixx="{inertia[0, 0]:.9f}" ixy="{inertia[0, 1]:.9f}" ixz="{inertia[0, 2]:.9f}" '
        f'iyy="{inertia[1, 1]:.9f}" iyz="{inertia[1, 2]:.9f}" izz="{inertia[2, 2]:.9f}"/>',
        "    </inertial>",
    ]
    lines += _elements("visual", part.visuals, frame, scale, name)
    lines += _elements("collision", part.collisions, frame, scale, name)
    lines.append("  </link>")
    return "\n".join(lines), mass


def physics_like(mobility: Mobility, category: str, kind: str) -> str:
    """The procedural category whose physics a real object gets (PHYSICS_LIKE): by its
    dataset category, else the import's, else a box (hinges) or a pen (slides)."""
    for name in (mobility.source_category, category):
        if name and name.lower() in PHYSICS_LIKE:
            return PHYSICS_LIKE[name.lower()]
    return "box" if kind == "revolute" else "pen"


def convert(folder: str | Path, category: str, task: str | None = None, scale: str | float = "auto") -> Converted:
    """Read, choose the joint, lay down if needed, scale, derive grasps; nothing is written."""
    mobility = read_mobility(folder)
    joint = choose_joint(mobility, task)
    kind = MOVABLE[joint.type]
    poses = link_poses(mobility, joint)
    moving_names = mobility.subtree(joint.child)
    base_names = [n for n in mobility.links if n not in moving_names]
    base, moving = part_geometry(mobility, base_names, poses), part_geometry(mobility, moving_names, poses)
    for role, part in (("base", base), ("moving", moving)):
        if not len(part.vertices):
            raise PartnetError(
                f"{mobility.urdf}: the {role} part of joint {joint.name!r} (links {', '.join(part.links)}) "
                "has no mesh geometry; the joint must connect two parts with meshes"
            )
    # Rest pose: stand the object z-up as the dataset's rpy does; lay tall thin ones down.
    everything = np.vstack([base.vertices, moving.vertices])
    extent = np.ptp(everything, axis=0)
    rest = np.eye(4)
    if extent[2] > LAY_DOWN_RATIO * max(extent[0], extent[1]):
        rest = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])  # z -> x
    for part in (base, moving):
        part.visuals = [(r, rest @ t) for r, t in part.visuals]
        part.collisions = [(r, rest @ t) for r, t in part.collisions]
        part.vertices = trimesh.transform_points(part.vertices, rest)
        part.hulls = [h.apply_transform(rest) for h in part.hulls]
    everything = trimesh.transform_points(everything, rest)
    if scale == "auto":
        factor = real_size(category) / float(np.ptp(everything, axis=0).max())
    else:
        factor = float(scale)
        if not factor > 0:
            raise PartnetError(f"--scale must be 'auto' or a positive number, got {scale!r}")
    joint_root = poses[joint.parent] @ joint.origin
    joint_root = rest @ joint_root
    axis = unit(joint_root[:3, :3] @ joint.axis)
    origin = joint_root[:3, 3] * factor
    lower, upper = joint.lower, joint.upper
    if kind == "prismatic":
        lower, upper = lower * factor, upper * factor
    if kind == "revolute" and spins_in_place(moving.vertices * factor, axis, origin):
        raise PartnetError(
            f"{mobility.folder}: refused: joint {joint.name!r} spins the {mobility.label(joint.child) or 'part'} "
            "about its own axis (a twist cap); unfolding, opening and closing need a part that swings "
            "about a hinge, and no task here turns a cap"
        )
    flipped = (
        kind == "revolute"
        and abs(axis[2]) < 0.7
        and opens_downwards(moving.vertices * factor, base.vertices * factor, axis, origin, lower, upper)
    )
    if flipped:  # the task's "open" is q up: make q raise the part's centre
        axis, lower, upper = -axis, -upper, -lower
    if task:
        candidates = [get_task(task).name]
    else:
        candidates = tasks_of(kind)
    fit, refused = fitting_tasks(kind, lower, upper, candidates)
    if not fit:
        raise PartnetError(f"{mobility.folder}: refused for {', '.join(refused)}: " + "; ".join(refused.values()))
    base_v, moving_v = base.vertices * factor, moving.vertices * factor
    base_hulls = [h.copy().apply_scale(factor) for h in base.hulls]
    moving_hulls = [h.copy().apply_scale(factor) for h in moving.hulls]
    keypoints_root, grasps_root = part_grasps(kind, axis, origin, base_v, moving_v, base_hulls, moving_hulls)
    warnings = grasp_warnings(grasps_root["moving"])
    base_link = first_geometric_link(mobility, base_names) or base_names[0]
    moving_link = first_geometric_link(mobility, moving_names) or moving_names[0]
    moving_frame = np.eye(4)
    moving_frame[:3, 3] = origin / factor  # the moving link's frame sits on the joint, unrotated
    like = physics_like(mobility, category, kind)
    physics = physics_for(like)
    base_xml, base_mass = _link_xml(base_link, base, np.eye(4), factor)
    moving_xml, moving_mass = _link_xml(moving_link, moving, moving_frame, factor)
    instance_id = f"{PREFIX}{category}/{mobility.folder.name}"
    joint_name = joint.name
    urdf_text = "\n".join(
        [
            '<?xml version="1.0"?>',
            f'<robot name="{instance_id}">',
            base_xml,
            moving_xml,
            f'  <joint name="{joint_name}" type="{joint.type if joint.type != "continuous" else "revolute"}">',
            f'    <parent link="{base_link}"/>',
            f'    <child link="{moving_link}"/>',
            f'    <origin xyz="{_fmt(origin)}" rpy="0 0 0"/>',
            f'    <axis xyz="{_fmt(axis)}"/>',
            f'    <limit lower="{lower:.6f}" upper="{upper:.6f}" effort="100" velocity="10"/>',
            f'    <dynamics damping="{physics.joint_damping:.6f}" friction="{physics.joint_friction:.6f}"/>',
            "  </joint>",
            "</robot>",
            "",
        ]
    )

    def to_moving(p) -> np.ndarray:  # moving frame: translated, unrotated
        return np.asarray(p) - origin

    links = {"base": base_link, "moving": moving_link}
    keypoints = {
        k: Keypoint(links[role], to_moving(p) if role == "moving" else p) for k, (role, p) in keypoints_root.items()
    }
    grasps = {
        "base": grasps_root["base"],
        "moving": Grasp(
            to_moving(grasps_root["moving"].point),
            grasps_root["moving"].approach,
            grasps_root["moving"].finger_axis,
            grasps_root["moving"].width,
        ),
    }

    def size(v: np.ndarray) -> list[float]:
        return [round(float(x), 6) for x in np.ptp(v, axis=0)]

    all_v = np.vstack([base_v, moving_v])
    index = int(mobility.folder.name) if mobility.folder.name.isdigit() else 0
    asset = ObjectAsset(
        instance_id=instance_id,
        category=f"{PREFIX}{category}",
        index=index,
        urdf_path="",
        base_link=base_link,
        moving_link=moving_link,
        joint=JointInfo(
            joint_name,
            kind,
            axis,
            origin,
            round(lower, 6),
            round(upper, 6),
            physics.joint_friction,
            physics.joint_damping,
            physics.holding_force,
        ),
        keypoints=keypoints,
        grasps=grasps,
        spawn_height=round(float(-all_v[:, 2].min()) + 1e-4, 6),
        mass=round(base_mass + moving_mass, 6),
        friction=SurfaceFriction(physics.static_friction, physics.dynamic_friction),
        colors={},
        extents={"object": size(all_v), "base": size(base_v), "moving": size(moving_v)},
    )
    others = [j for j in mobility.joints if j.type in MOVABLE and j is not joint]
    info = {
        "id": instance_id,
        "source": str(mobility.folder),
        "loader": LOADER_VERSION,
        "category": category,
        "scale": round(factor, 6),
        "physics_like": like,
        "mass": round(base_mass + moving_mass, 4),
        "axis_flipped": bool(flipped),
        "laid_down": bool(not np.allclose(rest, np.eye(4))),
        "task_joint": joint.name,
        "task_joint_type": joint.type,
        "part": mobility.label(joint.child),
        "joints": [
            {
                "name": j.name,
                "type": j.type,
                "part": mobility.label(j.child),
                "held": "task" if j is joint else ("fixed at rest" if j.type in MOVABLE else "fixed"),
            }
            for j in mobility.joints
        ],
        "fixed_at_rest": {j.name: j.rest for j in others},
        "base_links": base_names,
        "moving_links": moving_names,
        "tasks": fit,
        "refused_tasks": refused,
        "collision": "mobility_vhacd.urdf" if (mobility.folder / "mobility_vhacd.urdf").is_file() else "mobility.urdf",
        "warnings": warnings,
    }
    return Converted(asset, urdf_text, info)


def grasp_warnings(moving: Grasp) -> list[str]:
    """What the import can tell already about the annotated grasps: a moving part (a lid, a
    stapler's arm) wider where its hand grips it than the open hand (its collision hull, as
    ``part_grasps`` measured it) cannot be pinched there."""
    if moving.width <= MAX_WIDTH:
        return []
    return [
        f"the moving part's collision hull is {1000 * moving.width:.1f} mm thick where its hand grips it, "
        f"more than the open hand's {1000 * MAX_WIDTH:.0f} mm: its annotated grasp cannot pinch it (SAPIEN makes "
        "one convex hull of each collision mesh, so a hollow part in one mesh is solid)"
    ]
