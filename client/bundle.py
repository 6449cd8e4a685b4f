"""Checkpoint bundles: an uncompressed tar holding exactly model.safetensors and meta.json.

The server exports and imports this format; the client packs a checkpoint folder into it
to upload (``BiAdaptClient.import_checkpoint``).
"""

from __future__ import annotations

import io
import tarfile
import time
from pathlib import Path

MODEL_FILE, META_FILE = "model.safetensors", "meta.json"
BUNDLE_FILES = (MODEL_FILE, META_FILE)


def pack_bundle(files: dict[str, bytes], mtime: float | None = None) -> bytes:
    """Tar the two bundle files from memory."""
    missing = [name for name in BUNDLE_FILES if name not in files]
    if missing:
        raise ValueError(f"a bundle needs {', '.join(BUNDLE_FILES)}; missing {', '.join(missing)}")
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        for name in BUNDLE_FILES:
            member = tarfile.TarInfo(name)
            member.size, member.mtime, member.mode = len(files[name]), int(mtime if mtime is not None else time.time()), 0o644
            tar.addfile(member, io.BytesIO(files[name]))
    return buf.getvalue()


def pack_checkpoint_dir(directory: str | Path) -> bytes:
    """Bundle a checkpoint folder (as written by ``biadapt train``)."""
    directory = Path(directory)
    return pack_bundle({name: (directory / name).read_bytes() for name in BUNDLE_FILES if (directory / name).is_file()})
