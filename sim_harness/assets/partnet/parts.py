"""The task's joint of a ``Mobility`` and its two parts at rest: every other joint fixed
at its rest value, the links merged into the base part or the moving part (``PartGeometry``:
meshes, vertices and collision hulls in the root frame)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from biadapt.tasks import TASK_NAMES, get_task

from .mobility import MOVABLE, MeshRef, Mobility, PartnetError, UrdfJoint

PREFERRED_PARTS = ("lid", "screen", "cap", "door", "leg", "blade", "cover")
AVOIDED_PARTS = ("handle", "lock", "button", "wheel", "knob", "switch", "caster")


# ------------------------------------------------------------------------------ choosing the joint
def tasks_of(joint_type: str) -> list[str]:
    return [t for t in TASK_NAMES if get_task(t).joint_type == joint_type]


def _part_score(label: str) -> int:
    label = label.lower()
    return 2 * any(w in label for w in PREFERRED_PARTS) - 2 * any(w in label for w in AVOIDED_PARTS)


def choose_joint(mobility: Mobility, task: str | None) -> UrdfJoint:
    """The task's joint: movable, of the task's type, with a finite range; best part name first."""
    wanted = get_task(task).joint_type if task else None
    candidates = [j for j in mobility.joints if j.type in MOVABLE and (wanted is None or MOVABLE[j.type] == wanted)]
    ranged = [j for j in candidates if np.isfinite(j.upper - j.lower) and j.upper > j.lower]
    if not ranged:
        kinds = sorted({j.type for j in mobility.joints})
        need = f"a {wanted} joint" if wanted else "a movable joint"
        why = "with a finite range (lower < upper)" if candidates else f"(its joints are {', '.join(kinds) or 'none'})"
        raise PartnetError(
            f"{mobility.urdf}: no {need} {why}{f' for task {task}' if task else ''}; "
            "import it for a task of another joint type, or fix the joint's <limit>"
        )
    return max(ranged, key=lambda j: (_part_score(mobility.label(j.child)), j.upper - j.lower))


# ------------------------------------------------------------------------------ geometry at rest
def link_poses(mobility: Mobility, task_joint: UrdfJoint) -> dict[str, np.ndarray]:
    """Root-frame pose of every link with every joint at rest (the task joint at 0)."""
    poses = {mobility.root: np.eye(4)}
    stack = [mobility.root]
    while stack:
        name = stack.pop()
        for j in mobility.children_of(name):
            q = 0.0 if j is task_joint else j.rest
            poses[j.child] = poses[name] @ j.origin @ j.motion(q)
            stack.append(j.child)
    return poses


def load_mesh(ref: MeshRef) -> trimesh.Trimesh | None:
    try:
        mesh = trimesh.load(ref.filename, force="mesh", skip_materials=True, process=False)
    except Exception as err:  # noqa: BLE001  (trimesh raises many kinds)
        raise PartnetError(f"{ref.filename}: cannot read the mesh ({err}); re-export it as .obj") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.vertices) == 0:
        return None
    if not np.allclose(ref.scale, 1):
        mesh.apply_scale(ref.scale)
    return mesh


@dataclass
class PartGeometry:
    """One part (base or moving): its links, meshes and vertices in the root frame at rest."""

    links: list[str]
    visuals: list[tuple[MeshRef, np.ndarray]]  # (mesh, its root-frame transform before scaling)
    collisions: list[tuple[MeshRef, np.ndarray]]
    vertices: np.ndarray  # (N, 3) root frame, at rest, before scaling
    hulls: list[trimesh.Trimesh]  # collision hulls, root frame, before scaling


def part_geometry(mobility: Mobility, names: list[str], poses: dict[str, np.ndarray]) -> PartGeometry:
    visuals, collisions, chunks, hulls = [], [], [], []
    for name in names:
        link = mobility.links[name]
        for ref in link.visuals:
            visuals.append((ref, poses[name] @ ref.transform))
        for ref in link.collisions:
            collisions.append((ref, poses[name] @ ref.transform))
    for ref, transform in visuals or collisions:
        mesh = load_mesh(ref)
        if mesh is not None:
            chunks.append(trimesh.transform_points(mesh.vertices, transform))
    for ref, transform in collisions:
        mesh = load_mesh(ref)
        if mesh is None or len(mesh.vertices) < 4:
            continue
        with np.errstate(divide="ignore", invalid="ignore"):  # a flat piece's centre of mass is 0 / 0
            try:
                hull = mesh.convex_hull
                solid = hull.volume > 1e-12
            except Exception:  # noqa: BLE001  (flat pieces have no hull volume)
                continue
        if solid:
            hulls.append(hull.apply_transform(transform))
    if not chunks:
        return PartGeometry(names, visuals, collisions, np.zeros((0, 3)), hulls)
    return PartGeometry(names, visuals, collisions, np.vstack(chunks), hulls)


def first_geometric_link(mobility: Mobility, names: list[str]) -> str | None:
    return next((n for n in names if mobility.links[n].visuals or mobility.links[n].collisions), None)
