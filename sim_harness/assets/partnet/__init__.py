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

One job per module: ``mobility`` reads, ``parts`` chooses the joint and gathers the
two parts, ``grasps`` derives grasps and task fit, ``convert`` assembles the object,
``registry`` caches imports.
"""

from .convert import LOADER_VERSION, PHYSICS_LIKE, PREFIX, WALL_THICKNESS, Converted, convert, physics_like
from .grasps import fitting_tasks, part_grasps, reachable_travel
from .mobility import Mobility, PartnetError, read_mobility
from .parts import choose_joint
from .registry import content_key, import_folder, import_folders, imported_info, load_imported, read_index, registry_dir

__all__ = [
    "LOADER_VERSION",
    "PHYSICS_LIKE",
    "PREFIX",
    "WALL_THICKNESS",
    "Converted",
    "Mobility",
    "PartnetError",
    "choose_joint",
    "content_key",
    "convert",
    "fitting_tasks",
    "import_folder",
    "import_folders",
    "imported_info",
    "load_imported",
    "part_grasps",
    "physics_like",
    "read_index",
    "read_mobility",
    "reachable_travel",
    "registry_dir",
]
