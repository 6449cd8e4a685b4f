"""The import cache: each converted folder under ``<cache>/partnet-v4/``, keyed by the
hash of its files and the import options, and ``index.json`` from instance id to folder."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path

from ..asset import META_NAME, URDF_NAME, ObjectAsset
from .convert import LOADER_VERSION, PREFIX, convert
from .mobility import PartnetError


# ------------------------------------------------------------------------------ the registry
def registry_dir(cache_dir: str | Path | None = None) -> Path:
    from ..build import default_cache_dir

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


def import_folder(
    folder: str | Path,
    category: str,
    task: str | None = None,
    scale: str | float = "auto",
    cache_dir: str | Path | None = None,
) -> dict:
    """Convert one folder into the registry (reused when its content and options are cached);
    returns the import summary (id, category, joints, task_joint, scale, physics_like, mass, tasks,
    warnings)."""
    folder = Path(folder).resolve()
    if not folder.is_dir():
        raise PartnetError(f"{folder}: no such folder; give the path of a PartNet-Mobility object folder")
    if not (folder / "mobility.urdf").is_file():
        raise PartnetError(
            f"{folder}: no mobility.urdf; point at an object folder (<Category>/<id>/) of PartNet-Mobility"
        )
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
    return {
        "id": info["id"],
        "category": info["category"],
        "joints": info["joints"],
        "task_joint": info["task_joint"],
        "scale": info["scale"],
        "physics_like": info["physics_like"],
        "mass": info["mass"],
        "tasks": info["tasks"],
        "refused_tasks": info["refused_tasks"],
        "warnings": info["warnings"],
    }


def import_folders(
    paths: Sequence[str | Path],
    category: str,
    task: str | None = None,
    scale: str | float = "auto",
    cache_dir: str | Path | None = None,
) -> dict:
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
        raise ValueError(
            f"{instance_id!r} is not imported; run `biadapt assets import <folder> --category "
            f"{instance_id[len(PREFIX) :].split('/')[0]}` first"
        )
    directory = registry_dir(cache_dir) / index[instance_id]
    if not (directory / META_NAME).is_file():
        raise ValueError(f"{instance_id!r}: its registry folder {directory} is gone; import it again")
    return ObjectAsset.load(directory)


def imported_info(instance_id: str, cache_dir: str | Path | None = None) -> dict:
    load_imported(instance_id, cache_dir)
    return json.loads((registry_dir(cache_dir) / read_index(cache_dir)[instance_id] / "partnet.json").read_text())
