"""Logs committed under results/ are gzip-compressed, and every reader opens them as it opens
a live run's plain logs: an exported run reports exactly as the run it came from."""

import gzip
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from experiments.cells import table1_cell
from experiments.config import claim_run_dir, load_config
from experiments.pipeline import EpisodeLog, Experiment
from sim_harness.jsonl import append_json_lines, compress_json_lines, read_json_lines

pytestmark = [pytest.mark.subprocess]

REPO = Path(__file__).resolve().parents[2]
CONFIG = {
    "name": "tiny",
    "tasks": ["uncapping"],
    "table1": ["heuristic"],
    "table2": [],
    "budgets": [],
    "eval": {"episodes": 12, "efficiency_episodes": 1},
}


def _finished_run(tmp_path) -> tuple[Experiment, Path]:
    """A run folder whose heuristic cell has finished (12 episodes, mixed outcomes) and whose
    adaptation loop left an interaction log, as `biadapt experiment` leaves them."""
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(CONFIG))
    exp = Experiment(load_config(path), tmp_path / "run")
    claim_run_dir(exp.dir, exp.config)
    log = EpisodeLog(exp.episode_path(table1_cell("heuristic", "uncapping", 50)))
    for i in range(12):
        success = i % 3 != 0
        log.append(
            {
                "index": i,
                "instance_id": f"marker-{i % 3}",
                "seed": 100 + i,
                "success": success,
                "raw_success": success,
                "valid": i != 5,
                "invalid_reason": "palm_collision" if i == 5 else None,
                "object_shift": 0.01 if success else 0.07,
                "tilt_deg": 0.0,
            }
        )
    loop = exp.dir / "adapt" / "mapped" / "uncapping"
    loop.mkdir(parents=True)
    append_json_lines(loop / "interactions.jsonl", [{"index": i, "success": i == 1} for i in range(3)])
    (loop / "summary.json").write_text(json.dumps({"successes": 1}))
    exp.report()
    (exp.dir / "stages").mkdir()
    (exp.dir / "stages" / "evaluate.done").write_text(json.dumps({"seconds": 1.0}))
    return exp, path


def _export(run: Path, out: Path) -> None:
    subprocess.run(
        [sys.executable, str(REPO / "scripts" / "export_run.py"), str(run), str(out)],
        check=True,
        cwd=REPO,
        capture_output=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )


def test_an_exported_run_holds_compressed_logs_and_reports_as_the_live_run(tmp_path):
    live, config_path = _finished_run(tmp_path)
    out = tmp_path / "results" / "seed-0"
    _export(live.dir, out)
    key = table1_cell("heuristic", "uncapping", 50).key
    assert sorted(p.name for p in (out / "episodes").iterdir()) == [f"{key}.jsonl.gz"]
    assert sorted(p.name for p in (out / "adapt" / "mapped" / "uncapping").iterdir()) == [
        "interactions.jsonl.gz",
        "summary.json",
    ]
    cell = table1_cell("heuristic", "uncapping", 50)
    assert read_json_lines(out / "episodes" / f"{key}.jsonl") == read_json_lines(live.episode_path(cell))

    exported = Experiment(load_config(config_path), out)
    exported.report()  # `biadapt experiment --report-only` on the committed folder
    for name in ("tables.md", "cells.json", "table1.json"):
        assert (out / "results" / name).read_text() == (live.results_dir / name).read_text(), name

    first = {p.name: p.read_bytes() for p in (out / "episodes").iterdir()}
    _export(live.dir, tmp_path / "again")
    assert {
        p.name: p.read_bytes() for p in (tmp_path / "again" / "episodes").iterdir()
    } == first  # a re-export changes no byte


def test_a_compressed_log_reads_as_its_plain_rows_and_is_never_extended(tmp_path):
    plain = tmp_path / "cell.jsonl"
    append_json_lines(plain, [{"index": 0}, {"index": 1}])
    with open(plain, "a") as f:
        f.write('{"index": 2, "succ')  # a line cut short by a kill is skipped, compressed or not
    compress_json_lines(plain, tmp_path / "cell.jsonl.gz")
    assert gzip.decompress((tmp_path / "cell.jsonl.gz").read_bytes()) == plain.read_bytes()
    with pytest.raises(ValueError, match="both exist"):
        read_json_lines(plain)
    plain.unlink()
    assert read_json_lines(plain) == read_json_lines(tmp_path / "cell.jsonl.gz") == [{"index": 0}, {"index": 1}]
    with pytest.raises(ValueError, match="compressed log"):
        append_json_lines(plain, [{"index": 2}])
    assert not plain.exists()
    assert read_json_lines(tmp_path / "absent.jsonl") == []
