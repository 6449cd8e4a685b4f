"""Fine-tuning runs in a lower-priority worker process, and its job records, kept in the
store, outlive the server: after a crash GET /adapt/{id} says how each job ended."""

import json
import os
import signal
import time

import numpy as np
import pytest

from client import BiAdaptClient, InteractionRecord
from service.local import ServerProcess
from service.store import VersionStore

from service_helpers import TASK, TOKEN, add_version, observation, tiny_model


def trials(client, cloud, n=4):
    actions = client.propose(cloud, TASK, n_samples=4, top_k=n).actions
    return [InteractionRecord(cloud, a.p1, a.R1, a.p2, a.R2, i % 2 == 0) for i, a in enumerate(actions)]


def test_fine_tuning_runs_in_a_niced_worker_process(client, cloud, server):
    job = client.adapt("syn-pliers", TASK, trials(client, cloud), steps=2, name="in-worker", activate=False)
    done = client.wait_adapt(job.job_id, timeout=120)
    assert done.status == "succeeded" and done.result_version == "in-worker"
    record = json.loads((server.settings.checkpoint_dir / "jobs" / f"{job.job_id}.json").read_text())
    worker = record["worker_pid"]
    assert worker and worker != os.getpid(), "the job ran outside the serving process"
    ours = os.getpriority(os.PRIO_PROCESS, 0)
    assert os.getpriority(os.PRIO_PROCESS, worker) == min(19, ours + server.settings.adapt_niceness), (
        "the worker runs at a lower priority"
    )
    client.delete_checkpoint("in-worker")


def wait_for(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.subprocess
def test_job_records_survive_a_crash_and_say_how_each_job_ended(tmp_path):
    """... and a wait on a job that stops progressing gives up after its timeout."""
    store = VersionStore(tmp_path)
    add_version(store, "v1", tiny_model(seed=1), activate=True)
    # Priority is not what this test is about: an un-niced worker keeps it short on a busy machine.
    env = {
        "BIADAPT_CHECKPOINT_DIR": str(tmp_path),
        "BIADAPT_TOKEN": TOKEN,
        "BIADAPT_TORCH_THREADS": "1",
        "BIADAPT_ADAPT_NICENESS": "0",
    }
    cloud = observation().points
    server = ServerProcess(env).start()
    try:
        with BiAdaptClient(server.url, token=TOKEN, timeout=60) as client:
            finished = client.wait_adapt(
                client.adapt("syn-pliers", TASK, trials(client, cloud), steps=2, name="before-crash").job_id,
                timeout=120,
            )
            assert finished.status == "succeeded" and finished.activated
            long = client.adapt("syn-pliers", TASK, trials(client, cloud), steps=100_000, name="never-stored")
            wait_for(lambda: client.adapt_status(long.job_id).status == "running", 120, "the long job to run")
            worker = json.loads((tmp_path / "jobs" / f"{long.job_id}.json").read_text())["worker_pid"]
            os.kill(worker, signal.SIGSTOP)  # the job stalls: its progress stops moving
            try:
                with pytest.raises(TimeoutError, match="no progress for 1 s"):
                    client.wait_adapt(long.job_id, timeout=1.0)
            finally:
                os.kill(worker, signal.SIGCONT)
        os.kill(server.pid, signal.SIGKILL)  # the server crashes mid-job
        wait_for(lambda: not alive(worker), 30, "the orphaned worker to exit")
    finally:
        server.stop()
    restarted = ServerProcess(env).start()
    try:
        with BiAdaptClient(restarted.url, token=TOKEN, timeout=60) as client:
            before = client.adapt_status(finished.job_id)
            assert before.status == "succeeded" and before.result_version == "before-crash" and before.activated
            cut = client.adapt_status(long.job_id)
            assert cut.status == "interrupted" and cut.result_version is None and "stopped" in cut.error
            assert client.checkpoints().active[TASK] == "before-crash"
            assert "never-stored" not in {v.name for v in client.checkpoints().versions}
            assert np.isfinite(client.propose(cloud, TASK, n_samples=2, top_k=1).actions[0].score)
    finally:
        restarted.stop()


def test_a_wait_counts_only_time_without_progress_while_the_client_ran(monkeypatch):
    from client.client import _StallClock
    from contract.schemas import AdaptJobOut

    now = [0.0]
    monkeypatch.setattr("client.client.time.monotonic", lambda: now[0])
    clock = _StallClock(timeout=5.0, poll=0.2)  # a gap over 2 s between polls counts as 2 s

    def poll(after: float, progress: float) -> None:
        now[0] += after
        clock.check(
            AdaptJobOut(
                job_id="j", status="running", progress=progress, category="c", task=TASK, base_version="v", backbone="b"
            )
        )

    for second in range(1, 41):  # 40 s of a job that progresses: waited for, however long
        poll(1.0, progress=second / 100)
    poll(3600.0, progress=0.4)  # this process slept an hour, the job with it: counts 2 s, not 3600
    poll(1.0, progress=0.4)
    poll(1.0, progress=0.4)  # 4 s without progress: still waiting
    with pytest.raises(TimeoutError, match="at 40%: no progress for 5 s"):
        poll(1.5, progress=0.4)
