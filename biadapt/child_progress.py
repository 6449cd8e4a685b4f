"""A child process's progress, kept in a small JSON file that its parent polls.

``biadapt experiment`` runs training as ``biadapt train`` subprocesses (the harness never
imports torch); their rich bars do not reach the parent's terminal, so the child rewrites
this file at each step and the parent shows it in its own bar."""

from __future__ import annotations

import json
import os
from pathlib import Path


def write_progress(path: Path, state: dict) -> None:
    """Replace ``path`` with ``state`` atomically (a reader never sees half a file)."""
    partial = path.with_name(path.name + ".partial")
    partial.write_text(json.dumps(state))
    os.replace(partial, path)


def read_progress(path: Path) -> dict | None:
    """The last state written, or None before the first."""
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None
