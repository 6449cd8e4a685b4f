"""Checkpoint bundles: an uncompressed tar holding model.safetensors and meta.json; for a
version that added supporting-set sources (``/adapt`` with ``sources``), both files of that
folder, ``support/supporting_set.json`` and ``support/images.npz``: the weights and the
contacts they were adapted with travel together; and for a version that keeps offline
trials to rehearse while it is fine-tuned, ``rehearsal.safetensors`` (``models.rehearsal``).

The server exports and imports this format; the client packs a checkpoint folder into it
to upload (``BiAdaptClient.import_checkpoint``).
"""

from __future__ import annotations

import io
import tarfile
import time
from pathlib import Path

from biadapt.checkpoint_layout import (
    META_FILE,
    MODEL_FILE,
    REHEARSAL_FILE,
    SUPPORT_DIR,
    SUPPORT_IMAGES_FILE,
    SUPPORTING_SET_FILE,
)

BUNDLE_FILES = (MODEL_FILE, META_FILE)
SUPPORT_FILES = (f"{SUPPORT_DIR}/{SUPPORTING_SET_FILE}", f"{SUPPORT_DIR}/{SUPPORT_IMAGES_FILE}")  # both or neither
OPTIONAL_FILES = (*SUPPORT_FILES, REHEARSAL_FILE)  # what a version may hold beside its weights
ALL_FILES = (*BUNDLE_FILES, *OPTIONAL_FILES)


def bundle_members(files: dict[str, bytes] | list[str]) -> list[str]:
    """The members a bundle of these files holds, in order; ValueError if it is not one."""
    names = set(files)
    missing = [name for name in BUNDLE_FILES if name not in names]
    if missing:
        raise ValueError(f"a bundle needs {', '.join(BUNDLE_FILES)}; missing {', '.join(missing)}")
    support = [name for name in SUPPORT_FILES if name in names]
    if support and len(support) != len(SUPPORT_FILES):
        raise ValueError(f"a bundle holds both of {', '.join(SUPPORT_FILES)} or neither")
    unknown = sorted(names - set(ALL_FILES))
    if unknown:
        raise ValueError(
            f"a bundle holds {', '.join(BUNDLE_FILES)} (and optionally {', '.join(SUPPORT_FILES)}, "
            f"{REHEARSAL_FILE}); got {ascii(unknown)}"
        )
    return [*BUNDLE_FILES, *support, *([REHEARSAL_FILE] if REHEARSAL_FILE in names else [])]


def pack_bundle(files: dict[str, bytes], mtime: float | None = None) -> bytes:
    """Tar the bundle files from memory."""
    members = bundle_members(files)
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        for name in members:
            member = tarfile.TarInfo(name)
            member.size, member.mtime, member.mode = (
                len(files[name]),
                int(mtime if mtime is not None else time.time()),
                0o644,
            )
            tar.addfile(member, io.BytesIO(files[name]))
    return buf.getvalue()


def pack_checkpoint_dir(directory: str | Path, mtime: float | None = None) -> bytes:
    """Bundle a checkpoint folder (as written by ``biadapt train``, or a stored version)."""
    directory = Path(directory)
    return pack_bundle(
        {name: (directory / name).read_bytes() for name in ALL_FILES if (directory / name).is_file()}, mtime
    )
