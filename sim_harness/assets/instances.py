"""Instance ids, procedural or imported: ``laptop-3`` (built from category and index) or
``partnet:Box/100141`` (a real folder registered by ``biadapt assets import``)."""

from __future__ import annotations

from pathlib import Path

from .asset import ObjectAsset
from .partnet import PREFIX, load_imported


def is_imported(instance_id: str) -> bool:
    return str(instance_id).startswith(PREFIX)


def split_instance_id(instance_id: str) -> tuple[str, int]:
    """ "scissors-7" -> ("scissors", 7)."""
    category, _, index = str(instance_id).rpartition("-")
    if not category or not index.isdigit():
        raise ValueError(f"instance id must look like 'scissors-7' or 'partnet:Box/100141', got {instance_id!r}")
    return category, int(index)


def category_of(instance_id: str) -> str:
    """ "scissors-7" -> "scissors"; "partnet:Box/100141" -> "partnet:Box"."""
    if is_imported(instance_id):
        return str(instance_id).rpartition("/")[0]
    return split_instance_id(instance_id)[0]


def file_safe(instance_id: str) -> str:
    """An id usable as a file name: "partnet:Box/100141" -> "partnet_Box_100141"."""
    return str(instance_id).replace(":", "_").replace("/", "_")


def load_instance(instance_id: str, cache_dir: str | Path | None = None) -> ObjectAsset:
    """The asset of any instance id (procedural ones are built on first use)."""
    if is_imported(instance_id):
        return load_imported(instance_id, cache_dir)
    from .build import build_instance

    return build_instance(*split_instance_id(instance_id), cache_dir=cache_dir)
