"""Procedural articulated objects (URDF + convex meshes + meta.json), splits and loaders.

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
    "default_cache_dir",
    "get_category",
    "list_categories",
]
