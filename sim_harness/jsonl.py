"""Append-only JSON-lines files: how collections, adaptation logs and evaluations resume.

A row is appended and fsynced as soon as it is final; a reader skips a last line cut short
by a kill, so the work it described simply runs again.

A finished log may be stored gzip-compressed beside where it would be (``X.jsonl.gz`` for
``X.jsonl``, as the logs committed under ``results/`` are): every reader names the plain
path and gets the rows of whichever of the two exists.  A compressed log is finished, so
appending to it is refused.
"""

from __future__ import annotations

import gzip
import json
import os
from pathlib import Path


def compressed_path(path: str | Path) -> Path:
    """Where the compressed copy of the log ``path`` lives."""
    path = Path(path)
    return path if path.suffix == ".gz" else path.with_name(path.name + ".gz")


def stored_path(path: str | Path) -> Path | None:
    """The file that holds the log ``path`` (itself or its ``.gz`` copy), None if neither exists."""
    path, packed = Path(path), compressed_path(path)
    if path != packed and path.exists() and packed.exists():
        raise ValueError(f"{path} and {packed} both exist: one log stored twice (keep one of them)")
    return next((p for p in (path, packed) if p.exists()), None)


def read_json_lines(path: str | Path) -> list[dict]:
    """The rows of the log ``path`` (plain or ``.gz``); [] when it does not exist yet."""
    stored = stored_path(path)
    if stored is None:
        return []
    text = gzip.decompress(stored.read_bytes()).decode() if stored.suffix == ".gz" else stored.read_text()
    rows = []
    for line in text.splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def append_json_lines(path: str | Path, rows: list[dict]) -> None:
    packed = compressed_path(path)
    if packed.exists():
        raise ValueError(f"{packed} is a finished, compressed log; gunzip it to extend it (e.g. to resume a run)")
    with open(path, "a") as f:
        for row in rows:
            f.write(json.dumps(row) + "\n")
        f.flush()
        os.fsync(f.fileno())


def compress_json_lines(source: str | Path, target: str | Path) -> None:
    """Writes the log ``source`` to ``target`` gzip-compressed (level 9, no name or time in the
    header: the same rows give the same bytes, so a re-export changes no committed file)."""
    Path(target).write_bytes(gzip.compress(Path(source).read_bytes(), compresslevel=9, mtime=0))
