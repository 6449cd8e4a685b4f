"""Worker pools: a finished block runs every item; an interrupted one (SIGTERM through the
``biadapt`` command's handler) leaves no worker process behind."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from sim_harness.pool import worker_pool

from pool_helpers import no_state, slow_pid

pytestmark = [pytest.mark.subprocess]

INTERRUPTED = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, sys.argv[1])
    from biadapt.cli import exit_on_sigterm
    from sim_harness.pool import worker_pool
    from pool_helpers import no_state, slow_pid
    exit_on_sigterm()
    with worker_pool(no_state, slow_pid, 2) as pool:
        for item, pid in pool.imap_unordered(range(1000)):
            print(pid, flush=True)
    """
)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"  # a zombie has stopped


@pytest.mark.parametrize("workers", [1, 2])
def test_a_finished_pool_runs_every_item(workers):
    with worker_pool(no_state, slow_pid, workers) as pool:
        done = sorted(item for item, _ in pool.imap_unordered(range(6)))
    assert done == list(range(6))


def test_sigterm_stops_the_workers_with_the_run():
    here = str(Path(__file__).parent)
    child = subprocess.Popen([sys.executable, "-c", INTERRUPTED, here], stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None
    pids = {int(child.stdout.readline()) for _ in range(6)}  # both workers are now in a minute-long item
    child.send_signal(signal.SIGTERM)
    assert child.wait(timeout=30) == 128 + signal.SIGTERM
    deadline = time.monotonic() + 15
    while any(_alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in pids), f"workers {pids} outlived the interrupted run"
