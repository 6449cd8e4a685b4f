"""The version store: checkpoints as directories, and which one is active for each task.

Layout under ``root``::

    versions/<name>/model.safetensors, meta.json   one committed version each
    active.json                                    {task: name}
    .tmp-*/                                         writes in progress (or interrupted)

A version is written into a fresh ``.tmp-*`` directory, fsynced, then renamed into
``versions/`` in one ``os.replace``; ``active.json`` is replaced the same way.  A write cut
off at any point therefore leaves every committed version and the previous pointer intact;
leftovers are swept when the store opens.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import tarfile
import threading
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from client.bundle import BUNDLE_FILES, META_FILE, MODEL_FILE, pack_bundle
from client.schemas import VERSION_NAME_PATTERN
from service.errors import ApiError, bad_input

_NAME = re.compile(VERSION_NAME_PATTERN)


@dataclass(frozen=True)
class VersionInfo:
    name: str
    path: Path
    created: float
    meta: dict

    @property
    def task(self) -> str | None:
        task = self.meta.get("task")
        return task if isinstance(task, str) else None


def validate_name(name: str, field: str = "name") -> str:
    """A version name is a plain file name; anything path-like is refused."""
    if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name:
        raise bad_input(field, f"invalid checkpoint name {name!r}: use 1-64 of [A-Za-z0-9_.-], starting with a letter or digit, no '..'")
    return name


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_tree(path: Path) -> None:
    for f in path.iterdir():
        with open(f, "rb") as fh:
            os.fsync(fh.fileno())
    _fsync_dir(path)


def atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".tmp-{path.name}-{uuid.uuid4().hex}")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


class VersionStore:
    """Thread-safe; every state change is one atomic rename."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self.versions_dir = self.root / "versions"
        self.pointer = self.root / "active.json"
        self._lock = threading.RLock()
        self.versions_dir.mkdir(parents=True, exist_ok=True)
        for leftover in self.root.glob(".tmp-*"):
            shutil.rmtree(leftover, ignore_errors=True) if leftover.is_dir() else leftover.unlink(missing_ok=True)

    # -- reading
    def get(self, name: str) -> VersionInfo:
        path = self.versions_dir / validate_name(name)
        if not (path / MODEL_FILE).is_file():
            raise ApiError(404, f"unknown checkpoint version {name!r}", "name")
        try:
            meta = json.loads((path / META_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError) as err:
            raise ApiError(500, f"checkpoint {name!r} has an unreadable {META_FILE}: {err}") from None
        return VersionInfo(name, path, (path / MODEL_FILE).stat().st_mtime, meta if isinstance(meta, dict) else {})

    def list(self) -> list[VersionInfo]:
        names = sorted(p.name for p in self.versions_dir.iterdir() if _NAME.fullmatch(p.name) and (p / MODEL_FILE).is_file())
        return sorted((self.get(n) for n in names), key=lambda v: (v.created, v.name))

    def active(self) -> dict[str, str]:
        """task -> version, leaving out pointers to versions that are gone."""
        try:
            pointer = json.loads(self.pointer.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return {}
        return {t: n for t, n in pointer.items() if isinstance(n, str) and _NAME.fullmatch(n) and (self.versions_dir / n / MODEL_FILE).is_file()}

    # -- changing
    def set_active(self, task: str, name: str) -> dict[str, str]:
        with self._lock:
            self.get(name)
            pointer = {**self.active(), task: name}
            atomic_write_text(self.pointer, json.dumps(pointer, indent=1, sort_keys=True))
            return pointer

    def create(self, name: str, write: Callable[[Path], None], check: Callable[[Path], None] | None = None) -> VersionInfo:
        """Commit a new version: ``write`` fills a private directory, ``check`` may reject it
        (raise), and only then does it appear under its name."""
        validate_name(name)
        target = self.versions_dir / name
        if target.exists():
            raise ApiError(409, f"checkpoint version {name!r} already exists", "name")
        tmp = self.root / f".tmp-{uuid.uuid4().hex}"
        tmp.mkdir()
        try:
            write(tmp)
            missing = [f for f in BUNDLE_FILES if not (tmp / f).is_file()]
            if missing:
                raise ApiError(500, f"checkpoint writer left out {missing}")
            if check is not None:
                check(tmp)
            _fsync_tree(tmp)
            with self._lock:
                if target.exists():
                    raise ApiError(409, f"checkpoint version {name!r} already exists", "name")
                os.replace(tmp, target)
                _fsync_dir(self.versions_dir)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return self.get(name)

    def delete(self, name: str) -> None:
        with self._lock:
            info = self.get(name)
            holders = sorted(t for t, n in self.active().items() if n == name)
            if holders:
                raise ApiError(409, f"checkpoint {name!r} is active for {', '.join(holders)}; activate another version first", "name")
            trash = self.root / f".tmp-deleted-{uuid.uuid4().hex}"
            os.replace(info.path, trash)
            shutil.rmtree(trash, ignore_errors=True)

    # -- bundles: an uncompressed tar holding exactly model.safetensors and meta.json
    def export_bundle(self, name: str) -> bytes:
        info = self.get(name)
        return pack_bundle({fname: (info.path / fname).read_bytes() for fname in BUNDLE_FILES}, mtime=info.created)

    @staticmethod
    def read_bundle(bundle: bytes) -> dict[str, bytes]:
        """The two files of a bundle, read in memory (nothing is extracted by path)."""
        try:
            with tarfile.open(fileobj=io.BytesIO(bundle), mode="r:") as tar:
                members = tar.getmembers()
                names = sorted(m.name for m in members)
                if names != sorted(BUNDLE_FILES) or not all(m.isreg() for m in members):
                    raise bad_input("body", f"a bundle holds exactly the regular files {', '.join(BUNDLE_FILES)}; got {names}")
                files = {m.name: tar.extractfile(m).read() for m in members}  # type: ignore[union-attr]
        except tarfile.TarError as err:
            raise bad_input("body", f"not a checkpoint bundle (uncompressed tar): {err}") from None
        try:
            meta = json.loads(files[META_FILE])
        except ValueError as err:
            raise bad_input("body", f"{META_FILE} in the bundle is not JSON: {err}") from None
        if not isinstance(meta, dict):
            raise bad_input("body", f"{META_FILE} in the bundle must hold a JSON object")
        return files
