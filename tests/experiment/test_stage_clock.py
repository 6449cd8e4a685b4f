"""A stage's time counts every attempt: one killed mid-stage is timed by its last heartbeat,
one that failed to its end, and the attempt that finishes adds them up."""

import json
import subprocess
import sys
import textwrap
import time

import pytest

from experiments.stage_clock import StageClock

KILLED_ATTEMPT = textwrap.dedent(
    """
    import sys, time
    from experiments.stage_clock import StageClock
    with StageClock(sys.argv[1], "train", heartbeat_s=0.05):
        print("started", flush=True)
        time.sleep(60)
    """
)


@pytest.mark.subprocess
def test_a_killed_and_a_failed_attempt_count_in_the_finished_one(tmp_path):
    child = subprocess.Popen([sys.executable, "-c", KILLED_ATTEMPT, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None and child.stdout.readline().strip() == "started"
    time.sleep(1.0)
    child.kill()
    child.wait()
    assert (tmp_path / "train.running").exists(), "a killed attempt leaves its heartbeat"

    with pytest.raises(RuntimeError), StageClock(tmp_path, "train", heartbeat_s=0.05):
        time.sleep(0.3)
        raise RuntimeError("the stage failed")

    with StageClock(tmp_path, "train", heartbeat_s=0.05) as clock:
        time.sleep(0.2)
    marker = clock.marker()
    killed, failed = marker["cut_attempts"]
    assert 0.5 <= killed["seconds"] <= 2.0, killed  # up to its last beat before the kill (1 s, less a late beat)
    assert 0.3 <= failed["seconds"] <= 1.0, failed  # to its end
    assert killed["started"] < failed["started"] < clock.started
    assert marker["seconds"] >= 0.2
    assert marker["seconds_all_attempts"] == pytest.approx(marker["seconds"] + killed["seconds"] + failed["seconds"])
    assert not (tmp_path / "train.running").exists(), "the finished attempt leaves no heartbeat"
    assert json.loads(json.dumps(marker)) == marker, "the marker is plain JSON"


def test_a_stage_that_has_not_finished_has_no_marker(tmp_path):
    clock = StageClock(tmp_path, "evaluate")
    with pytest.raises(RuntimeError, match="has not finished"):
        clock.marker()
    with StageClock(tmp_path, "evaluate") as first:
        pass
    assert first.marker()["cut_attempts"] == [] and first.marker()["seconds_all_attempts"] == first.marker()["seconds"]
