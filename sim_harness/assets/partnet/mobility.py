"""Reading a PartNet-Mobility folder: ``mobility.urdf`` (collision from
``mobility_vhacd.urdf`` when present), ``semantics.txt`` and ``meta.json``, into typed
records (``Mobility``, ``UrdfLink``, ``UrdfJoint``, ``MeshRef``); malformed numbers raise
``PartnetError`` naming the file, element and attribute."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

MOVABLE = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}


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
            raise PartnetError(
                f"{self.urdf}: expected one root link, found {roots or 'none'}; "
                "every link but one must be a joint's child"
            )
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
        raise PartnetError(
            f"{where}: {what}={raw!r} is not {count} finite number{'s' if count > 1 else ''}; "
            "fix that attribute in the file (or re-download the object), then import again"
        )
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
            raise PartnetError(
                f"{where}: mesh file {filename!r} not found in {folder}; restore the file or remove the element"
            )
        scale = _numbers(mesh.get("scale"), 3, "1 1 1", where, "<mesh scale")
        refs.append(MeshRef(path, _origin(element, where), scale))
    return refs


def read_mobility(folder: str | Path) -> Mobility:
    """Parse a PartNet-Mobility folder; errors name the file, element and attribute."""
    folder = Path(folder).resolve()
    urdf = folder / "mobility.urdf"
    if not urdf.is_file():
        raise PartnetError(
            f"{folder}: no mobility.urdf; point at an object folder (<Category>/<id>/) of PartNet-Mobility"
        )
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
        links[name] = UrdfLink(
            name,
            _mesh_refs(link, "visual", folder, urdf),
            _mesh_refs(collision_source, "collision", folder, source_file),
        )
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
        joints.append(
            UrdfJoint(
                name,
                kind,
                parent_link,
                child_link,
                _origin(element, where),
                axis / max(np.linalg.norm(axis), 1e-12),
                lower,
                upper,
            )
        )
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
