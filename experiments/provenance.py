"""Which code ran a run folder: one line per start or resume in ``<run>/provenance.jsonl``.

A run spans sessions and may be resumed on newer code; ``harness.json`` refuses a harness
whose outcomes moved, but a changed recipe or network would mix silently. Each start
records the commit (and whether the tree had uncommitted changes) and the packages that
decide results, and a resume on another commit says so."""

from __future__ import annotations

import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

from sim_harness.jsonl import append_json_lines, read_json_lines

REPO_ROOT = Path(__file__).resolve().parents[1]
RESULT_PACKAGES = ("sapien", "torch", "numpy")


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(REPO_ROOT), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def current() -> dict:
    """This process's code: commit (None outside a git checkout), dirty, package versions."""
    from sim_harness import HARNESS_VERSION

    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "commit": _git("rev-parse", "HEAD"),
        "dirty": None if status is None else bool(status),
        "harness": HARNESS_VERSION,
        "python": sys.version.split()[0],
        "packages": {p: _version(p) for p in RESULT_PACKAGES},
    }


def record_start(run_dir: Path) -> str | None:
    """Append this start to the folder's provenance; returns a warning when the folder ran
    before on another commit (or either run had uncommitted changes), else None."""
    path = run_dir / "provenance.jsonl"
    earlier = read_json_lines(path)
    now = current()
    append_json_lines(path, [{"started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **now}])
    commits = {row.get("commit") for row in earlier}
    if earlier and (commits != {now["commit"]} or now["dirty"] or any(row.get("dirty") for row in earlier)):
        return (
            f"{run_dir} ran before on commit(s) {', '.join(sorted(str(c)[:10] for c in commits))}; this is "
            f"{str(now['commit'])[:10]}{' with uncommitted changes' if now['dirty'] else ''}: its results may mix "
            f"code versions ({path})"
        )
    return None


def record_run_start(run_dir: Path) -> None:
    """``record_start``, its warning printed: what a run calls as it starts (a git process)."""
    from sim_harness.progress import stderr

    warning = record_start(run_dir)
    if warning:
        stderr.print(f"[yellow]warning:[/] {warning}")
