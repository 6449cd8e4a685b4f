"""Append-only JSON-lines files: how collections, adaptation logs and evaluations resume.

A row is appended and fsynced as soon as it is final; a reader skips a last line cut short
by a kill, so the work it described simply runs again.
"""

from __future__ import annotations

import json
import os
from pathlib import Path


def read_json_lines(path: str | Path) -> list[dict]:
    path = Path(path)
    rows = []
    for line in path.read_text().splitlines() if path.exists() else []:
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def append_json_lines(path: str | Path, rows: list[dict]) -> None:
    with open(path, "a") as f:
        for row in rows:
            f.write(json.dumps(row) + "\n")
        f.flush()
        os.fsync(f.fileno())
