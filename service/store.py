"""The version store: checkpoints as directories, and which one is active for each task.

Layout under ``root``::

    versions/<name>/model.safetensors, meta.json   one committed version each
    versions/<name>/support/                       sources the version added to its task's supporting set (optional)
    versions/<name>/rehearsal.safetensors          offline trials /adapt can rehearse (optional, models.rehearsal)
    active.json                                    {task: name}
    jobs/<job_id>.json                             adaptation job records (service.jobs)
    .tmp-*/                                         writes in progress (or interrupted)

A version is written into a fresh ``.tmp-*`` directory, fsynced, then renamed into
``versions/`` in one ``os.replace``; ``active.json`` is replaced the same way.  A write cut
off at any point therefore leaves every committed version and the previous pointer intact;
leftovers are swept when the store opens.
"""

from __future__ import annotations

import builtins
import io
import json
import logging
import os
import re
import shutil
import tarfile
import threading
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from biadapt.tasks import TASK_NAMES
from contract.bundle import (
    ALL_FILES,
    BUNDLE_FILES,
    META_FILE,
    MODEL_FILE,
    REHEARSAL_FILE,
    bundle_members,
    pack_checkpoint_dir,
)
from contract.schemas import MAX_META_BYTES, MAX_META_DEPTH, VERSION_NAME_MAX, VERSION_NAME_PATTERN
from service.errors import ApiError, bad_input

log = logging.getLogger("biadapt.service")
_PATTERN = re.compile(VERSION_NAME_PATTERN)


def is_version_name(name: object) -> bool:
    return isinstance(name, str) and len(name) <= VERSION_NAME_MAX and _PATTERN.fullmatch(name) is not None


def checkpoint_task(meta: dict) -> str:
    """The task of a checkpoint: the one place it is read.  ``meta["task"]`` must be one of the
    five, exactly, and agree with the task of the config the weights are loaded with."""
    task, config = meta.get("task"), meta.get("config")
    if not isinstance(task, str) or task not in TASK_NAMES:
        raise ValueError(f"{META_FILE} names no valid task (expected one of {', '.join(TASK_NAMES)})")
    if not isinstance(config, dict) or config.get("task") != task:
        raise ValueError(f"{META_FILE} says task {task!r} but its config is for another task")
    return task


@dataclass(frozen=True)
class VersionInfo:
    name: str
    path: Path
    created: float
    meta: dict

    @property
    def task(self) -> str | None:
        """The checkpoint's validated task; None when its meta.json names none it can serve."""
        try:
            return checkpoint_task(self.meta)
        except ValueError:
            return None

    @property
    def has_rehearsal(self) -> bool:
        """Whether it holds a rehearsal sample (``/adapt`` with ``rehearsal_weight`` > 0 needs one)."""
        return (self.path / REHEARSAL_FILE).is_file()


def validate_name(name: str, field: str = "name") -> str:
    """A version name is a plain file name; anything path-like is refused."""
    if not is_version_name(name):
        raise bad_input(
            field,
            f"invalid checkpoint name {name!r}: use 1-64 of [A-Za-z0-9_.-], starting with a letter or digit, no '..'",
        )
    return name


def json_depth_at_most(text: bytes, limit: int) -> bool:
    """Whether JSON ``text`` nests at most ``limit`` deep (scanned, so no recursion)."""
    depth, in_string, escaped = 0, False, False
    for byte in text:
        if in_string:
            if escaped:
                escaped = False
            elif byte == 0x5C:  # backslash
                escaped = True
            elif byte == 0x22:  # quote
                in_string = False
        elif byte == 0x22:
            in_string = True
        elif byte in (0x5B, 0x7B):  # [ {
            depth += 1
            if depth > limit:
                return False
        elif byte in (0x5D, 0x7D):
            depth -= 1
    return True


def parse_meta(raw: bytes) -> dict:
    """A bundle's meta.json, bounded in size and depth, with a valid task (ValueError if not)."""
    if len(raw) > MAX_META_BYTES:
        raise ValueError(f"{META_FILE} has {len(raw)} bytes; at most {MAX_META_BYTES}")
    if not json_depth_at_most(raw, MAX_META_DEPTH):
        raise ValueError(f"{META_FILE} is nested deeper than {MAX_META_DEPTH} levels")
    try:
        meta = json.loads(raw)
    except ValueError as err:
        raise ValueError(f"{META_FILE} is not JSON: {err}") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{META_FILE} must hold a JSON object")
    checkpoint_task(meta)
    return meta


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_tree(path: Path) -> None:
    for f in path.iterdir():
        if f.is_dir():
            _fsync_tree(f)
            continue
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

    def __init__(self, root: str | Path, sweep: bool = True):
        """``sweep``: remove leftovers of interrupted writes (only the serving process does;
        a worker opening the same store must not delete writes in progress)."""
        self.root = Path(root)
        self.versions_dir = self.root / "versions"
        self.jobs_dir = self.root / "jobs"
        self.pointer = self.root / "active.json"
        self._lock = threading.RLock()
        self.versions_dir.mkdir(parents=True, exist_ok=True)
        self.jobs_dir.mkdir(exist_ok=True)
        if sweep:
            for leftover in [*self.root.glob(".tmp-*"), *self.jobs_dir.glob(".tmp-*")]:
                shutil.rmtree(leftover, ignore_errors=True) if leftover.is_dir() else leftover.unlink(missing_ok=True)

    # -- reading
    def get(self, name: str) -> VersionInfo:
        path = self.versions_dir / validate_name(name)
        if not (path / MODEL_FILE).is_file():
            raise ApiError(404, f"unknown checkpoint version {name!r}", "name")
        try:
            meta = json.loads((path / META_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as err:
            log.warning("checkpoint %s: unreadable %s: %s", name, META_FILE, err)
            meta = {}
        return VersionInfo(name, path, (path / MODEL_FILE).stat().st_mtime, meta if isinstance(meta, dict) else {})

    def list(self) -> list[VersionInfo]:
        names = sorted(
            p.name for p in self.versions_dir.iterdir() if is_version_name(p.name) and (p / MODEL_FILE).is_file()
        )
        return sorted((self.get(n) for n in names), key=lambda v: (v.created, v.name))

    def read_pointer(self) -> tuple[dict[str, str], builtins.list[str]]:  # builtins: `list` is a method here
        """The usable entries of ``active.json`` (task -> version) and why others were skipped.
        An entry is usable when its task is one of the five, its version exists and that
        version's validated task is the same; nothing in the file can stop the server."""
        try:
            pointer = json.loads(self.pointer.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return {}, []
        except (OSError, ValueError, RecursionError):
            return {}, ["active.json is unreadable (not a JSON object); no version was activated from it"]
        if not isinstance(pointer, dict):
            return {}, ["active.json is not a JSON object; no version was activated from it"]
        usable, skipped = {}, []
        for task, name in pointer.items():
            shown = ascii(task)
            if task not in TASK_NAMES:
                skipped.append(f"active.json: skipped entry {shown}: not one of the tasks {', '.join(TASK_NAMES)}")
            elif not is_version_name(name):
                skipped.append(f"active.json: skipped entry for {task}: {ascii(name)} is not a version name")
            elif not (self.versions_dir / name / MODEL_FILE).is_file():
                skipped.append(f"active.json: skipped entry for {task}: version {name} is gone")
            elif self.get(name).task != task:
                skipped.append(
                    f"active.json: skipped entry for {task}: version {name} is not a valid {task} checkpoint"
                )
            else:
                usable[task] = name
        return usable, skipped

    def active(self) -> dict[str, str]:
        """task -> version, leaving out entries that cannot be served (see ``read_pointer``)."""
        return self.read_pointer()[0]

    # -- changing
    def set_active(self, task: str, name: str) -> dict[str, str]:
        with self._lock:
            if self.get(name).task != task:
                raise ApiError(422, f"checkpoint {name!r} is not a valid {task} checkpoint", "name")
            pointer = {**self.active(), task: name}
            atomic_write_text(self.pointer, json.dumps(pointer, indent=1, sort_keys=True))
            return pointer

    def create(
        self, name: str, write: Callable[[Path], object], check: Callable[[Path], object] | None = None
    ) -> VersionInfo:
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
                log.error("checkpoint writer for %s left out %s", name, missing)
                raise ApiError(500, "internal error: the checkpoint could not be written")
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
                raise ApiError(
                    409,
                    f"checkpoint {name!r} is active for {', '.join(holders)}; activate another version first",
                    "name",
                )
            trash = self.root / f".tmp-deleted-{uuid.uuid4().hex}"
            os.replace(info.path, trash)
            shutil.rmtree(trash, ignore_errors=True)

    # -- bundles: an uncompressed tar of model.safetensors, meta.json and optionally support/ and the
    # rehearsal sample (contract.bundle)
    def export_bundle(self, name: str) -> bytes:
        info = self.get(name)
        return pack_checkpoint_dir(info.path, mtime=info.created)

    @staticmethod
    def read_bundle(bundle: bytes) -> dict[str, bytes]:
        """The files of a bundle, read in memory (nothing is extracted by path).  Members
        are checked before any is read: the known names only, plain (not sparse) files,
        whose sizes add up to no more than the bundle itself, so nothing unpacks to more
        than was uploaded."""
        limit = len(ALL_FILES)
        try:
            with tarfile.open(fileobj=io.BytesIO(bundle), mode="r:") as tar:
                members = []
                for member in tar:
                    members.append(member)
                    if len(members) > limit:
                        raise bad_input("body", f"a bundle holds at most {limit} files; got more members")
                try:
                    bundle_members([m.name for m in members])
                except ValueError as err:
                    raise bad_input("body", str(err)) from None
                if len({m.name for m in members}) != len(members):
                    raise bad_input("body", "a bundle member appears twice")
                if any(m.issparse() for m in members):
                    raise bad_input("body", "a sparse member is refused")
                if not all(m.isreg() for m in members):
                    raise bad_input("body", "a bundle holds regular files only; got a link or special file")
                if sum(m.size for m in members) > len(bundle):
                    raise bad_input("body", "the members claim more bytes than the bundle holds")
                files = {m.name: tar.extractfile(m).read() for m in members}  # type: ignore[union-attr]
        except tarfile.TarError:
            raise bad_input("body", "not a checkpoint bundle (an uncompressed tar)") from None
        try:
            parse_meta(files[META_FILE])
        except ValueError as err:
            raise bad_input("body", f"the bundle's {err}") from None
        return files

    @staticmethod
    def write_bundle_files(directory: Path, files: dict[str, bytes]) -> None:
        """A bundle's files (as ``read_bundle`` checked them) into a version directory."""
        for name, data in files.items():
            (directory / name).parent.mkdir(parents=True, exist_ok=True)
            (directory / name).write_bytes(data)
