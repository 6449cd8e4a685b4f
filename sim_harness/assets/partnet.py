"""Real PartNet-Mobility folders as harness objects: read, choose the task's joint, convert.

A folder (``mobility.urdf``, meshes, ``semantics.txt``) becomes the same two-part
``ObjectAsset`` as a procedural object, written as ``object.urdf`` + ``meta.json`` into the
asset cache (the meshes stay in the user's folder; the URDF points at them). Stock
PartNet-Mobility structure is handled as follows:

* **Empty base and y-up**: the root is whatever link no joint moves (usually the empty
  ``<link name="base"/>``); its fixed joint's ``rpy`` turns the dataset's y-up into z-up.
  Every link's pose is composed down from the root, so the converted object stands z-up
  and the root's empty link disappears (the base part is the root of the new URDF).
* **The task's joint** is chosen among the movable joints of the task's type (revolute for
  unfolding/opening/closing, prismatic for uncapping/capping) by the part names in
  ``semantics.txt`` (``lid``, ``screen``, ``cap``, ``leg``... preferred; ``handle``,
  ``lock``, ``button``... avoided), then by the larger range.
* **Every other joint is fixed at its rest value** (0 clipped into its limits): the links
  it connects are merged into the base part or the moving part (the subtree of the task
  joint's child), so the harness sees exactly one movable joint.
* **slider+** (prismatic joint into a geometry-free ``link_N_helper``, then a continuous
  joint into the part): the task uses the prismatic joint; the twist is fixed at 0.
* **Collision**: SAPIEN 3's URDF loader turns each ``<collision>`` mesh file into ONE convex
  hull (``load_multiple_collisions_from_file`` is off by default; see
  ``sapien/wrapper/urdf_loader.py``), so a non-convex part needs several pieces.
  ``mobility_vhacd.urdf`` (stock PartNet-Mobility's convex decomposition) supplies the
  collision elements of each link when present; otherwise the URDF's own collision meshes
  are used, one hull each (PartNet parts are split into many small meshes already).
* **Rest pose**: an object much taller than wide (a pen standing on its end) is laid on
  its side, so it does not fall over when placed on the ground.
* **Scale**: ``auto`` enlarges the object so its largest extent matches the harness's
  objects of its kind (``sim_harness.assets.scale.REAL_SIZES``): two Panda hands fit on
  it, as on DualAfford's ~1 m objects. Prismatic ranges scale with the object.
* **Malformed numbers** raise ``PartnetError`` naming the file, the joint or link, the
  attribute and what to do.

Grasps and keypoints come from the parts' meshes, the joint axis and origin, all in the
converted z-up frame (see ``part_grasps``).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from biadapt.tasks import TASK_NAMES, get_task

from .asset import META_NAME, URDF_NAME, Grasp, JointInfo, Keypoint, ObjectAsset, SurfaceFriction
from .geometry import Piece
from .physics import PART_DENSITY, physics_for
from .scale import real_size
from .urdf import link_inertia

LOADER_VERSION = "partnet-v2"
PREFIX = "partnet:"
MAX_WIDTH = 0.08  # Panda hand opening
MOVABLE = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}
PREFERRED_PARTS = ("lid", "screen", "cap", "door", "leg", "blade", "cover")
AVOIDED_PARTS = ("handle", "lock", "button", "wheel", "knob", "switch", "caster")
LAY_DOWN_RATIO = 2.0  # taller than this times its width: laid on its side
# Physics conventions of the procedural category each real one resembles (physics.py), by
# the object's PartNet-Mobility category (meta.json's model_cat), else the import's category.
PHYSICS_LIKE = {"laptop": "laptop", "box": "box", "suitcase": "box", "stapler": "pliers", "scissors": "scissors",
                "pen": "pen", "bottle": "marker", "kettle": "marker", "kitchenpot": "marker"}
# Real parts weigh what procedural ones do, PART_DENSITY times their material volume. The
# collision hulls are solid, so a hollow part (a box's body, a bottle, a suitcase's shell)
# would weigh its enclosed volume: each hull counts at most its surface times this wall
# thickness (a 4-5 mm wall of a real object at the harness's 2-2.5x scale), which leaves
# solid parts (laptop slabs, pens, staplers) at their hull volume.
WALL_THICKNESS = 0.01  # m


class PartnetError(ValueError):
    """A folder that cannot be imported; the message says where and what to do."""


# ------------------------------------------------------------------------------ reading
@dataclass
class MeshRef:
    filename: Path  # absolute
    transform: np.ndarray  # 4x4, element origin in its link frame
    scale: np.ndarray  # (3,) the <mesh scale> attribute


@dataclass
class UrdfLink:
    name: str
    visuals: list[MeshRef] = field(default_factory=list)
    collisions: list[MeshRef] = field(default_factory=list)


@dataclass
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # 4x4
    axis: np.ndarray  # (3,) unit, joint frame
    lower: float
    upper: float

    def motion(self, q: float) -> np.ndarray:
        if self.type in ("revolute", "continuous"):
            return trimesh.transformations.rotation_matrix(q, self.axis)
        if self.type == "prismatic":
            m = np.eye(4)
            m[:3, 3] = self.axis * q
            return m
        return np.eye(4)

    @property
    def rest(self) -> float:
        return float(np.clip(0.0, self.lower, self.upper)) if np.isfinite(self.lower) else 0.0


@dataclass
class Mobility:
    folder: Path
    urdf: Path
    links: dict[str, UrdfLink]
    joints: list[UrdfJoint]
    labels: dict[str, str]  # link -> semantic part name
    source_category: str | None = None  # meta.json's model_cat (e.g. Stapler), when the folder has one

    @property
    def root(self) -> str:
        children = {j.child for j in self.joints}
        roots = [name for name in self.links if name not in children]
        if len(roots) != 1:
            raise PartnetError(f"{self.urdf}: expected one root link, found {roots or 'none'}; "
                               "every link but one must be a joint's child")
        return roots[0]

    def children_of(self, name: str) -> list[UrdfJoint]:
        return [j for j in self.joints if j.parent == name]

    def subtree(self, name: str) -> list[str]:
        out = [name]
        for j in self.children_of(name):
            out += self.subtree(j.child)
        return out

    def label(self, link: str) -> str:
        """Part name of a link, or of the first labelled link below it (a slider+ helper)."""
        for name in self.subtree(link):
            if name in self.labels:
                return self.labels[name]
        return ""


def _numbers(text: str | None, count: int, default: str, where: str, what: str) -> np.ndarray:
    raw = default if text is None else text
    try:
        values = np.array([float(v) for v in raw.split()], dtype=float)
    except ValueError:
        values = None
    if values is None or values.shape != (count,) or not np.all(np.isfinite(values)):
        raise PartnetError(f"{where}: {what}={raw!r} is not {count} finite number{'s' if count > 1 else ''}; "
                           "fix that attribute in the file (or re-download the object), then import again")
    return values


def _origin(element, where: str) -> np.ndarray:
    origin = element.find("origin") if element is not None else None
    xyz = _numbers(origin.get("xyz") if origin is not None else None, 3, "0 0 0", where, "<origin xyz")
    rpy = _numbers(origin.get("rpy") if origin is not None else None, 3, "0 0 0", where, "<origin rpy")
    roll, pitch, yaw = rpy
    matrix = trimesh.transformations.euler_matrix(roll, pitch, yaw, axes="sxyz")
    matrix[:3, 3] = xyz
    return matrix


def _mesh_refs(link, tag: str, folder: Path, urdf: Path) -> list[MeshRef]:
    refs = []
    for k, element in enumerate(link.findall(tag)):
        mesh = element.find("geometry/mesh")
        if mesh is None:
            continue
        where = f"{urdf}: link {link.get('name')!r} <{tag}> #{k}"
        filename = mesh.get("filename")
        if not filename:
            raise PartnetError(f"{where}: <mesh> has no filename attribute; name the mesh file or remove the element")
        path = (folder / filename).resolve()
        if not path.is_file():
            raise PartnetError(f"{where}: mesh file {filename!r} not found in {folder}; restore the file or remove the element")
        scale = _numbers(mesh.get("scale"), 3, "1 1 1", where, "<mesh scale")
        refs.append(MeshRef(path, _origin(element, where), scale))
    return refs


def read_mobility(folder: str | Path) -> Mobility:
    """Parse a PartNet-Mobility folder; errors name the file, element and attribute."""
    folder = Path(folder).resolve()
    urdf = folder / "mobility.urdf"
    if not urdf.is_file():
        raise PartnetError(f"{folder}: no mobility.urdf; point at an object folder (<Category>/<id>/) of PartNet-Mobility")
    try:
        robot = ET.parse(urdf).getroot()
    except ET.ParseError as err:
        raise PartnetError(f"{urdf}: not valid XML ({err}); re-download the object") from None
    vhacd = folder / "mobility_vhacd.urdf"
    vhacd_links = {}
    if vhacd.is_file():
        vhacd_links = {link.get("name"): link for link in ET.parse(vhacd).getroot().findall("link")}
    links: dict[str, UrdfLink] = {}
    for link in robot.findall("link"):
        name = link.get("name")
        if not name:
            raise PartnetError(f"{urdf}: a <link> has no name; fix the file (or re-download the object)")
        collision_source, source_file = (vhacd_links[name], vhacd) if name in vhacd_links else (link, urdf)
        links[name] = UrdfLink(name, _mesh_refs(link, "visual", folder, urdf),
                               _mesh_refs(collision_source, "collision", folder, source_file))
    joints = []
    for element in robot.findall("joint"):
        name, kind = element.get("name"), element.get("type")
        where = f"{urdf}: joint {name!r}"
        if not name or not kind:
            raise PartnetError(f"{where}: a <joint> needs a name and a type; fix the joint")
        parent, child = element.find("parent"), element.find("child")
        parent_link = parent.get("link") if parent is not None else None
        child_link = child.get("link") if child is not None else None
        if parent_link is None or child_link is None or parent_link not in links or child_link not in links:
            raise PartnetError(f"{where}: <parent>/<child> must name links of the file; fix the joint")
        axis_el = element.find("axis")
        axis = _numbers(axis_el.get("xyz") if axis_el is not None else None, 3, "1 0 0", where, "<axis xyz")
        if kind in MOVABLE and np.linalg.norm(axis) < 1e-9:
            raise PartnetError(f"{where}: <axis xyz> is zero; give the joint a direction")
        lower, upper = -np.inf, np.inf
        limit = element.find("limit")
        if kind in ("revolute", "prismatic"):
            if limit is None:
                raise PartnetError(f"{where}: a {kind} joint needs <limit lower=... upper=...>; add it")
            lower = float(_numbers(limit.get("lower"), 1, "0", where, "<limit lower")[0])
            upper = float(_numbers(limit.get("upper"), 1, "0", where, "<limit upper")[0])
        joints.append(UrdfJoint(name, kind, parent_link, child_link, _origin(element, where),
                                axis / max(np.linalg.norm(axis), 1e-12), lower, upper))
    return Mobility(folder, urdf, links, joints, _semantics(folder), _model_category(folder))


def _model_category(folder: Path) -> str | None:
    """The dataset's own category of the object (meta.json's model_cat), if it says."""
    try:
        value = json.loads((folder / "meta.json").read_text()).get("model_cat")
    except (OSError, ValueError, AttributeError):
        return None
    return value if isinstance(value, str) and value else None


def _semantics(folder: Path) -> dict[str, str]:
    """``link_N <joint kind> <part name>`` lines of semantics.txt."""
    path = folder / "semantics.txt"
    if not path.is_file():
        return {}
    return {p[0]: p[2] for p in (line.split() for line in path.read_text().splitlines()) if len(p) >= 3}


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
        raise PartnetError(f"{mobility.urdf}: no {need} {why}{f' for task {task}' if task else ''}; "
                           "import it for a task of another joint type, or fix the joint's <limit>")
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


def _load_mesh(ref: MeshRef) -> trimesh.Trimesh | None:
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


def _part(mobility: Mobility, names: list[str], poses: dict[str, np.ndarray]) -> PartGeometry:
    visuals, collisions, chunks, hulls = [], [], [], []
    for name in names:
        link = mobility.links[name]
        for ref in link.visuals:
            visuals.append((ref, poses[name] @ ref.transform))
        for ref in link.collisions:
            collisions.append((ref, poses[name] @ ref.transform))
    for ref, transform in visuals or collisions:
        mesh = _load_mesh(ref)
        if mesh is not None:
            chunks.append(trimesh.transform_points(mesh.vertices, transform))
    for ref, transform in collisions:
        mesh = _load_mesh(ref)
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


def _geometric(mobility: Mobility, names: list[str]) -> str | None:
    return next((n for n in names if mobility.links[n].visuals or mobility.links[n].collisions), None)


# ------------------------------------------------------------------------------ grasps from parts
def _centre(vertices: np.ndarray) -> np.ndarray:
    """Bounding-box centre (vertex means lean towards densely meshed details like hinges)."""
    return 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else v


def _horizontal(v) -> np.ndarray:
    return _unit([v[0], v[1], 0.0])


def _width(vertices: np.ndarray, center: np.ndarray, finger: np.ndarray, radius: float) -> float:
    """Extent along the finger axis of the part's vertices near ``center``."""
    near = vertices[np.linalg.norm(vertices - center, axis=1) < radius]
    return float(min(np.ptp(near @ finger), MAX_WIDTH)) if len(near) > 1 else MAX_WIDTH / 2


def _near_centre(vertices: np.ndarray, score: np.ndarray, along: np.ndarray, frac: float = 0.9) -> np.ndarray:
    """Among the vertices scoring within ``frac`` of the best, the one nearest the part's
    middle along ``along`` (an edge's middle, not a corner)."""
    top = vertices[score >= score.min() + frac * (score.max() - score.min())]
    middle = vertices @ along
    mid = 0.5 * (middle.min() + middle.max())
    return top[int(np.argmin(np.abs(top @ along - mid)))]


def part_grasps(kind: str, axis: np.ndarray, origin: np.ndarray, base: np.ndarray, moving: np.ndarray):
    """Keypoints and grasps (root frame, z up, scaled) from both parts' vertices, the joint
    axis and origin. Rules, by joint:

    * revolute, hinge roughly horizontal (lids, screens, staplers): the moving part is held
      at its free edge, approached along the part towards the hinge, fingers closing across
      its thickness (the motion that raises q); the base is pinched from above at its edge
      farthest from the hinge, fingers closing away from the hinge.
    * revolute, hinge roughly vertical (scissors lying flat): both parts from above, midway
      between their tip and centre, fingers along the direction that opens them.
    * prismatic along a horizontal axis (a pen lying down): both parts from above, midway
      between their far end and centre, fingers across the axis.
    * prismatic along a vertical axis (pot and kettle lids): the lid's top (its knob) and the
      body's point farthest from the axis (a handle), approached horizontally towards the
      axis from two perpendicular sides.
    Signs follow the asset contract: revolute, moving along +finger_axis raises q;
    prismatic, along approach x finger_axis raises q (for the base: lowers the moving part's).
    """
    down = np.array([0.0, 0.0, -1.0])
    rel_b, rel_m = base - origin, moving - origin
    if kind == "revolute":
        def radial(rel: np.ndarray) -> np.ndarray:
            return rel - np.outer(rel @ axis, axis)

        r_b, r_m = np.linalg.norm(radial(rel_b), axis=1), np.linalg.norm(radial(rel_m), axis=1)
        base_tip = _near_centre(base, r_b, axis)
        moving_tip = _near_centre(moving, r_m, axis)
        out_m = _unit(radial((moving_tip - origin)[None])[0])
        out_b = _unit(radial((base_tip - origin)[None])[0])
        if abs(axis[2]) < 0.7:  # a horizontal hinge
            finger_m = _unit(np.cross(axis, out_m))
            point_m = moving_tip - 0.008 * out_m
            moving_grasp = Grasp(point_m, -out_m, finger_m, _width(moving, point_m, finger_m, 0.03))
            near = base[np.linalg.norm((base - base_tip)[:, :2], axis=1) < 0.03]
            finger_b = _horizontal(out_b)
            point_b = np.array([*base_tip[:2], near[:, 2].max() - 0.012]) - 0.01 * finger_b
            base_grasp = Grasp(point_b, down, finger_b, _width(base, point_b, finger_b, 0.03))
        else:
            grasps = []
            for verts, tip, out, sign in ((moving, moving_tip, out_m, 1.0), (base, base_tip, out_b, -1.0)):
                point = (tip + _centre(verts)) / 2
                near = verts[np.linalg.norm((verts - point)[:, :2], axis=1) < 0.03]
                point[2] = 0.5 * (near[:, 2].min() + near[:, 2].max()) if len(near) else point[2]
                finger = _horizontal(sign * np.cross(axis, out))
                grasps.append(Grasp(point, down, finger, _width(verts, point, finger, 0.03)))
            moving_grasp, base_grasp = grasps
        names = ("pivot", "base_tip", "moving_tip", "base_grip", "moving_grip")
    else:
        s_b, s_m = rel_b @ axis, rel_m @ axis
        base_tip = _near_centre(base, -s_b, down)
        moving_tip = _near_centre(moving, s_m, down)
        if abs(axis[2]) < 0.7:  # lying down: both from above
            finger_m = _unit(np.cross(axis, down))
            grasps = []
            for verts, tip, finger in ((moving, moving_tip, finger_m), (base, base_tip, -finger_m)):
                point = (tip + _centre(verts)) / 2
                near = verts[np.linalg.norm((verts - point)[:, :2], axis=1) < 0.03]
                point[2] = 0.5 * (near[:, 2].min() + near[:, 2].max()) if len(near) else point[2]
                grasps.append(Grasp(point, down, finger, _width(verts, point, finger, 0.03)))
            moving_grasp, base_grasp = grasps
        else:  # standing: from the sides
            up = axis if axis[2] > 0 else -axis
            top = moving[s_m >= s_m.max() - 0.03 * max(np.ptp(s_m), 1e-6) - 0.01]
            point_m = top.mean(axis=0)
            off_axis = rel_b - np.outer(rel_b @ up, up)
            far = int(np.argmax(np.linalg.norm(off_axis[:, :2], axis=1)))
            out_b = _horizontal(off_axis[far])
            out_m = _horizontal(np.cross(up, out_b))
            approach_m, approach_b = -out_m, -out_b
            finger_m = _unit(np.cross(axis, approach_m))
            point_b = base[far] - 0.01 * out_b
            moving_grasp = Grasp(point_m, approach_m, finger_m, _width(moving, point_m, finger_m, 0.02))
            finger_b = -_unit(np.cross(axis, approach_b))
            base_grasp = Grasp(point_b, approach_b, finger_b, _width(base, point_b, finger_b, 0.03))
        names = ("joint", "body_end", "cap_end", "body_grip", "cap_grip")
    points = (origin, base_tip, moving_tip, np.asarray(base_grasp.point), np.asarray(moving_grasp.point))
    roles = ("base", "base", "moving", "base", "moving")
    return dict(zip(names, zip(roles, points, strict=True), strict=True)), {"base": base_grasp, "moving": moving_grasp}


def _spins_in_place(moving: np.ndarray, axis: np.ndarray, origin: np.ndarray) -> bool:
    """Whether the part is round about the revolute axis and centred on it (a twist cap),
    unlike a hinged lid (off the axis) or a scissors leg (on it, but long and thin)."""
    rel = moving - origin
    flat = rel - np.outer(rel @ axis, axis)  # the part seen along the axis
    centre = _centre(flat)
    spread = np.linalg.eigvalsh(np.cov((flat - flat.mean(axis=0)).T))[1:]  # the two in-plane variances
    round_ = spread[0] > 0 and np.sqrt(spread[1] / spread[0]) < 1.5
    return bool(round_ and np.linalg.norm(centre) < 0.1 * float(np.ptp(moving, axis=0).max()))


def _opens_downwards(moving: np.ndarray, axis: np.ndarray, origin: np.ndarray, lower: float, upper: float) -> bool:
    """Whether the part's centre sits lower at the upper limit than at the lower one (a
    lid's closed end is where it lies lowest)."""
    centre = _centre(moving) - origin
    def height(q: float) -> float:
        return (trimesh.transformations.rotation_matrix(q, axis)[:3, :3] @ centre)[2]

    return bool(height(upper) < height(lower))


# ------------------------------------------------------------------------------ scale and tasks
def reachable_travel(task: str, lower: float, upper: float) -> float:
    """How far the joint can move in the task's direction from the task's start."""
    from sim_harness.tasks import get_sim_task

    sim_task = get_sim_task(task)
    lo, hi = sim_task.start_fraction
    span = upper - lower
    return span * (1.0 - hi) if get_task(task).direction > 0 else span * lo


def fitting_tasks(kind: str, lower: float, upper: float, tasks: list[str]) -> tuple[list[str], dict[str, str]]:
    """Tasks the joint can succeed at, and a reason for each refused one (prismatic travel)."""
    from sim_harness.tasks import get_sim_task

    fit, refused = [], {}
    for task in tasks:
        need = get_sim_task(task).criteria.prismatic_distance
        travel = reachable_travel(task, lower, upper)
        if kind == "prismatic" and travel <= need:
            refused[task] = (f"its scaled prismatic range ({upper - lower:.3f} m) lets {task} move the part only "
                             f"{travel:.3f} m from the task's start, and success needs more than {need} m; "
                             f"import it with a larger --scale (at least x{need / max(travel, 1e-9):.2f} of this one) "
                             "or for another task")
        else:
            fit.append(task)
    return fit, refused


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


def _elements(tag: str, refs: list[tuple[MeshRef, np.ndarray]], frame: np.ndarray, scale: float, prefix: str) -> list[str]:
    lines = []
    for k, (ref, transform) in enumerate(refs):
        local = np.linalg.inv(frame) @ transform
        name = f' name="{prefix}_{k:03d}"' if tag == "visual" else ""
        lines += [f"    <{tag}{name}>",
                  f'      <origin xyz="{_fmt(local[:3, 3] * scale)}" rpy="{_fmt(_rpy(local))}"/>',
                  f'      <geometry><mesh filename="{ref.filename}" scale="{_fmt(ref.scale * scale)}"/></geometry>',
                  f"    </{tag}>"]
    return lines


def _link_xml(name: str, part: PartGeometry, frame: np.ndarray, scale: float) -> tuple[str, float]:
    hulls = [Piece(h.copy().apply_transform(np.linalg.inv(frame)).apply_scale(scale), (1, 1, 1, 1), "hull") for h in part.hulls]
    if not hulls:
        raise PartnetError(f"link {name!r}: no collision mesh with volume; the part needs collision geometry")
    walls = [PART_DENSITY * min(1.0, h.mesh.area * WALL_THICKNESS / h.mesh.volume) for h in hulls]  # see WALL_THICKNESS
    mass, com, inertia = link_inertia(hulls, walls)
    lines = [f'  <link name="{name}">', "    <inertial>", f'      <origin xyz="{_fmt(com)}" rpy="0 0 0"/>',
             f'      <mass value="{mass:.6f}"/>',
             f'      <inertia ixx="{inertia[0, 0]:.9f}" ixy="{inertia[0, 1]:.9f}" ixz="{inertia[0, 2]:.9f}" '
             f'iyy="{inertia[1, 1]:.9f}" iyz="{inertia[1, 2]:.9f}" izz="{inertia[2, 2]:.9f}"/>', "    </inertial>"]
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
    base, moving = _part(mobility, base_names, poses), _part(mobility, moving_names, poses)
    for role, part in (("base", base), ("moving", moving)):
        if not len(part.vertices):
            raise PartnetError(f"{mobility.urdf}: the {role} part of joint {joint.name!r} (links {', '.join(part.links)}) "
                               "has no mesh geometry; the joint must connect two parts with meshes")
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
    axis = _unit(joint_root[:3, :3] @ joint.axis)
    origin = joint_root[:3, 3] * factor
    lower, upper = joint.lower, joint.upper
    if kind == "prismatic":
        lower, upper = lower * factor, upper * factor
    if kind == "revolute" and _spins_in_place(moving.vertices * factor, axis, origin):
        raise PartnetError(f"{mobility.folder}: refused: joint {joint.name!r} spins the {mobility.label(joint.child) or 'part'} "
                           "about its own axis (a twist cap); unfolding, opening and closing need a part that swings "
                           "about a hinge, and no task here turns a cap")
    flipped = kind == "revolute" and abs(axis[2]) < 0.7 and _opens_downwards(moving.vertices * factor, axis, origin, lower, upper)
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
    keypoints_root, grasps_root = part_grasps(kind, axis, origin, base_v, moving_v)
    base_link = _geometric(mobility, base_names) or base_names[0]
    moving_link = _geometric(mobility, moving_names) or moving_names[0]
    moving_frame = np.eye(4)
    moving_frame[:3, 3] = origin / factor  # the moving link's frame sits on the joint, unrotated
    like = physics_like(mobility, category, kind)
    physics = physics_for(like)
    base_xml, base_mass = _link_xml(base_link, base, np.eye(4), factor)
    moving_xml, moving_mass = _link_xml(moving_link, moving, moving_frame, factor)
    instance_id = f"{PREFIX}{category}/{mobility.folder.name}"
    joint_name = joint.name
    urdf_text = "\n".join([
        '<?xml version="1.0"?>', f'<robot name="{instance_id}">', base_xml, moving_xml,
        f'  <joint name="{joint_name}" type="{joint.type if joint.type != "continuous" else "revolute"}">',
        f'    <parent link="{base_link}"/>', f'    <child link="{moving_link}"/>',
        f'    <origin xyz="{_fmt(origin)}" rpy="0 0 0"/>', f'    <axis xyz="{_fmt(axis)}"/>',
        f'    <limit lower="{lower:.6f}" upper="{upper:.6f}" effort="100" velocity="10"/>',
        f'    <dynamics damping="{physics.joint_damping:.6f}" friction="{physics.joint_friction:.6f}"/>',
        "  </joint>", "</robot>", ""])
    def to_moving(p) -> np.ndarray:  # moving frame: translated, unrotated
        return np.asarray(p) - origin

    links = {"base": base_link, "moving": moving_link}
    keypoints = {k: Keypoint(links[role], to_moving(p) if role == "moving" else p) for k, (role, p) in keypoints_root.items()}
    grasps = {"base": grasps_root["base"],
              "moving": Grasp(to_moving(grasps_root["moving"].point), grasps_root["moving"].approach,
                              grasps_root["moving"].finger_axis, grasps_root["moving"].width)}
    def size(v: np.ndarray) -> list[float]:
        return [round(float(x), 6) for x in np.ptp(v, axis=0)]

    all_v = np.vstack([base_v, moving_v])
    index = int(mobility.folder.name) if mobility.folder.name.isdigit() else 0
    asset = ObjectAsset(
        instance_id=instance_id, category=f"{PREFIX}{category}", index=index, urdf_path="", base_link=base_link,
        moving_link=moving_link,
        joint=JointInfo(joint_name, kind, axis, origin, round(lower, 6), round(upper, 6), physics.joint_friction,
                        physics.joint_damping),
        keypoints=keypoints, grasps=grasps, spawn_height=round(float(-all_v[:, 2].min()) + 1e-4, 6),
        mass=round(base_mass + moving_mass, 6), friction=SurfaceFriction(physics.static_friction, physics.dynamic_friction),
        colors={}, extents={"object": size(all_v), "base": size(base_v), "moving": size(moving_v)})
    others = [j for j in mobility.joints if j.type in MOVABLE and j is not joint]
    info = {
        "id": instance_id, "source": str(mobility.folder), "loader": LOADER_VERSION, "category": category,
        "scale": round(factor, 6), "physics_like": like, "mass": round(base_mass + moving_mass, 4),
        "axis_flipped": bool(flipped), "laid_down": bool(not np.allclose(rest, np.eye(4))),
        "task_joint": joint.name, "task_joint_type": joint.type, "part": mobility.label(joint.child),
        "joints": [{"name": j.name, "type": j.type, "part": mobility.label(j.child),
                    "held": "task" if j is joint else ("fixed at rest" if j.type in MOVABLE else "fixed")} for j in mobility.joints],
        "fixed_at_rest": {j.name: j.rest for j in others},
        "base_links": base_names, "moving_links": moving_names, "tasks": fit, "refused_tasks": refused,
        "collision": "mobility_vhacd.urdf" if (mobility.folder / "mobility_vhacd.urdf").is_file() else "mobility.urdf",
    }
    return Converted(asset, urdf_text, info)


# ------------------------------------------------------------------------------ the registry
def registry_dir(cache_dir: str | Path | None = None) -> Path:
    from .build import default_cache_dir

    return (Path(cache_dir) if cache_dir is not None else default_cache_dir()) / LOADER_VERSION


def content_key(folder: Path, category: str, task: str | None, scale) -> str:
    """Hash of every file of the folder (names and bytes) and the import options."""
    digest = hashlib.sha256(json.dumps([LOADER_VERSION, category, task, str(scale)]).encode())
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(folder)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _index_path(cache_dir) -> Path:
    return registry_dir(cache_dir) / "index.json"


def read_index(cache_dir: str | Path | None = None) -> dict[str, str]:
    """Imported instance id -> its folder name in the registry."""
    path = _index_path(cache_dir)
    return json.loads(path.read_text()) if path.is_file() else {}


def _write_index(index: dict, cache_dir) -> None:
    path = _index_path(cache_dir)
    tmp = path.with_name(f".index.json.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(index, indent=1, sort_keys=True) + "\n")
    tmp.replace(path)


def import_folder(folder: str | Path, category: str, task: str | None = None, scale: str | float = "auto",
                  cache_dir: str | Path | None = None) -> dict:
    """Convert one folder into the registry (reused when its content and options are cached);
    returns the import summary (id, category, joints, task_joint, scale, physics_like, mass, tasks)."""
    folder = Path(folder).resolve()
    if not folder.is_dir():
        raise PartnetError(f"{folder}: no such folder; give the path of a PartNet-Mobility object folder")
    if not (folder / "mobility.urdf").is_file():
        raise PartnetError(f"{folder}: no mobility.urdf; point at an object folder (<Category>/<id>/) of PartNet-Mobility")
    key = content_key(folder, category, task, scale)
    root = registry_dir(cache_dir)
    target = root / f"{category}-{folder.name}-{key}"
    info_path = target / "partnet.json"
    if info_path.is_file() and json.loads(info_path.read_text())["source"] == str(folder):
        info = json.loads(info_path.read_text())
    else:
        converted = convert(folder, category, task, scale)
        tmp = root / f".{target.name}.tmp-{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        (tmp / URDF_NAME).write_text(converted.urdf_text)
        converted.asset.urdf_path = str((target / URDF_NAME).resolve())
        converted.asset.save(tmp)
        (tmp / "partnet.json").write_text(json.dumps(converted.info, indent=1) + "\n")
        shutil.rmtree(target, ignore_errors=True)
        tmp.rename(target)
        info = converted.info
    index = read_index(cache_dir)
    index[info["id"]] = target.name
    _write_index(index, cache_dir)
    return {"id": info["id"], "category": info["category"], "joints": info["joints"], "task_joint": info["task_joint"],
            "scale": info["scale"], "physics_like": info["physics_like"], "mass": info["mass"], "tasks": info["tasks"],
            "refused_tasks": info["refused_tasks"]}


def import_folders(paths: Sequence[str | Path], category: str, task: str | None = None, scale: str | float = "auto",
                   cache_dir: str | Path | None = None) -> dict:
    """Import each object folder (a category folder stands for its object folders); one bad
    folder does not stop the others. Returns {"imported": [...], "errors": [{"path", "error"}]}."""
    folders = []
    for path in map(Path, paths):
        if path.is_dir() and not (path / "mobility.urdf").is_file() and any(p.is_dir() for p in path.iterdir()):
            folders += sorted(p for p in path.iterdir() if p.is_dir())
        else:
            folders.append(path)
    imported, errors = [], []
    for folder in folders:
        try:
            imported.append(import_folder(folder, category, task, scale, cache_dir))
        except (PartnetError, OSError) as err:
            errors.append({"path": str(folder), "error": str(err)})
    return {"imported": imported, "errors": errors}


def load_imported(instance_id: str, cache_dir: str | Path | None = None) -> ObjectAsset:
    """The asset of an imported instance (``partnet:Box/100141``)."""
    index = read_index(cache_dir)
    if instance_id not in index:
        raise ValueError(f"{instance_id!r} is not imported; run `biadapt assets import <folder> --category "
                         f"{instance_id[len(PREFIX):].split('/')[0]}` first")
    directory = registry_dir(cache_dir) / index[instance_id]
    if not (directory / META_NAME).is_file():
        raise ValueError(f"{instance_id!r}: its registry folder {directory} is gone; import it again")
    return ObjectAsset.load(directory)


def imported_info(instance_id: str, cache_dir: str | Path | None = None) -> dict:
    load_imported(instance_id, cache_dir)
    return json.loads((registry_dir(cache_dir) / read_index(cache_dir)[instance_id] / "partnet.json").read_text())
