"""Procedural and imported (PartNet-Mobility) articulated objects (URDF + convex meshes + meta.json), splits and loaders.

See docs/contracts.md ("Assets") for the metadata every consumer relies on.
"""

from .asset import Grasp, JointInfo, Keypoint, ObjectAsset, SurfaceFriction
from .build import (
    CATEGORIES,
    GENERATOR_VERSION,
    INSTANCES_PER_CATEGORY,
    all_instances,
    build_instance,
    default_cache_dir,
    list_categories,
)
from .categories import get_category
from .instances import category_of, is_imported, load_instance, split_instance_id

__all__ = [
    "CATEGORIES",
    "GENERATOR_VERSION",
    "INSTANCES_PER_CATEGORY",
    "Grasp",
    "JointInfo",
    "Keypoint",
    "ObjectAsset",
    "SurfaceFriction",
    "all_instances",
    "build_instance",
    "category_of",
    "is_imported",
    "load_instance",
    "split_instance_id",
    "default_cache_dir",
    "get_category",
    "list_categories",
]
