"""`biadapt replay` reads the logs as they are committed: compressed (`X.jsonl.gz`)."""

import pytest

from sim_harness.jsonl import append_json_lines, compress_json_lines
from sim_harness.replay import ReplayError, read_episode_rows

ROWS = [{"index": 0, "seed": 7, "success": True}, {"index": 1, "seed": 8, "success": False}]


def test_a_compressed_log_is_read_by_its_plain_name_or_its_own(tmp_path):
    plain = tmp_path / "cell.jsonl"
    append_json_lines(plain, ROWS)
    compress_json_lines(plain, tmp_path / "cell.jsonl.gz")
    plain.unlink()
    assert read_episode_rows(plain) == ROWS
    assert read_episode_rows(tmp_path / "cell.jsonl.gz") == ROWS


def test_a_missing_log_is_refused_naming_both_files(tmp_path):
    with pytest.raises(ReplayError, match=r"cell\.jsonl: no such file \(nor cell\.jsonl\.gz\)"):
        read_episode_rows(tmp_path / "cell.jsonl")
