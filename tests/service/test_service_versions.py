"""Activation and rollback, /propose answering while /adapt trains, and interrupted writes."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest

from biadapt.tasks import TASK_NAMES
from client import InteractionRecord
from models.checkpoint import load_checkpoint, save_checkpoint
from service.store import VersionStore

from service_helpers import TASK, TOKEN, add_version, observation, tiny_model


def test_activation_and_rollback(client, cloud, server):
    first = client.propose(cloud, TASK, n_samples=4, top_k=1)
    listing = client.activate("v2")
    assert listing.active[TASK] == "v2" and [v.is_active for v in listing.versions if v.name == "v2"] == [True]
    second = client.propose(cloud, TASK, n_samples=4, top_k=1)
    assert second.version == "v2" and not np.array_equal(first.actions[0].R1, second.actions[0].R1)
    pointer = json.loads((server.settings.checkpoint_dir / "active.json").read_text())
    assert pointer == {TASK: "v2"}, "the activation is on disk, for the next start"
    client.activate("v1")  # roll back
    back = client.propose(cloud, TASK, n_samples=4, top_k=1)
    assert back.version == "v1" and np.array_equal(back.actions[0].R1, first.actions[0].R1)


def test_propose_keeps_answering_while_adapt_trains(client, cloud):
    """The job is sized to outlast a few proposals on any machine (steps=300: about 12 s of
    training here); once proposals have been answered across advancing progress, the test
    only waits for the job to end."""
    seed_actions = client.propose(cloud, TASK, n_samples=4, top_k=4).actions
    trials = [InteractionRecord(cloud, a.p1, a.R1, a.p2, a.R2, i % 2 == 0) for i, a in enumerate(seed_actions)]
    job = client.adapt("syn-pliers", TASK, trials, steps=300, lr=1e-3, name="adapted-long")
    try:
        answered_during_training = []
        while (status := client.adapt_status(job.job_id)).status in ("queued", "running"):
            if len(set(answered_during_training)) >= 3:
                break
            result = client.propose(cloud, TASK, n_samples=4, top_k=1)
            if client.adapt_status(job.job_id).status == "running":
                assert result.version == "v1"
                answered_during_training.append(status.progress)
        client.wait_adapt(job.job_id, timeout=600)  # raises if the job failed
        assert len(answered_during_training) >= 3, "propose must answer while training runs"
        assert answered_during_training[-1] > answered_during_training[0], "progress advances"
        assert client.propose(cloud, TASK, n_samples=4, top_k=1).version == "adapted-long"
    finally:  # the next tests expect v1 active, whatever happened here
        with contextlib.suppress(Exception):
            client.wait_adapt(job.job_id, timeout=600)
        client.activate("v1")
        with contextlib.suppress(Exception):
            client.delete_checkpoint("adapted-long")


def test_adapt_without_activation_leaves_the_active_version(client, cloud):
    a = client.propose(cloud, TASK, n_samples=4, top_k=1).actions[0]
    job = client.adapt(
        "syn-pliers",
        TASK,
        [InteractionRecord(cloud, a.p1, a.R1, a.p2, a.R2, True)],
        steps=2,
        name="candidate",
        activate=False,
    )
    done = client.wait_adapt(job.job_id, timeout=60)
    assert done.result_version == "candidate" and not done.activated
    assert client.checkpoints().active[TASK] == "v1"
    client.delete_checkpoint("candidate")


WRITER = textwrap.dedent("""
    import os, signal, sys
    from service.store import VersionStore
    from service_helpers import add_version, tiny_model
    from models.checkpoint import save_checkpoint

    store = VersionStore(sys.argv[1])
    def half_written(d):
        save_checkpoint(tiny_model(seed=9), d, {"note": "never committed"})
        data = (d / "model.safetensors").read_bytes()
        (d / "model.safetensors").write_bytes(data[: len(data) // 2])
        os.kill(os.getpid(), signal.SIGKILL)  # the process dies mid-write
    store.create("v3", half_written)
""")


@pytest.mark.subprocess
def test_interrupted_checkpoint_write_leaves_earlier_versions_loadable(tmp_path):
    store = VersionStore(tmp_path)
    add_version(store, "v1", tiny_model(seed=1), activate=True)
    add_version(store, "v2", tiny_model(seed=2))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.getcwd(), os.path.dirname(__file__)])}
    proc = subprocess.run(
        [sys.executable, "-c", WRITER, str(tmp_path)], env=env, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert list(tmp_path.glob(".tmp-*")), "the interrupted write left its private folder"
    # A pointer update cut off before its rename leaves only a temp file too.
    (tmp_path / ".tmp-active.json-cut").write_text('{"unfolding": "v')

    reopened = VersionStore(tmp_path)
    assert [v.name for v in reopened.list()] == ["v1", "v2"] and reopened.active() == {TASK: "v1"}
    assert not list(tmp_path.glob(".tmp-*")), "leftovers are swept on open"
    for v in reopened.list():
        load_checkpoint(v.path)


def test_failed_check_commits_nothing(tmp_path):
    store = VersionStore(tmp_path)
    add_version(store, "v1", tiny_model(seed=1), activate=True)

    def refuse(d):
        raise ValueError("not loadable")

    with pytest.raises(ValueError):
        store.create("v2", lambda d: save_checkpoint(tiny_model(), d), check=refuse)
    assert [v.name for v in store.list()] == ["v1"] and not list(tmp_path.glob(".tmp-*"))


def test_concurrent_activations_leave_a_consistent_pointer(server, client):
    errors = []

    def flip(name):
        try:
            for _ in range(5):
                client.activate(name)  # httpx.Client may be shared by threads
        except Exception as err:  # noqa: BLE001
            errors.append(err)

    threads = [threading.Thread(target=flip, args=(n,)) for n in ("v1", "v2")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    on_disk = json.loads((server.settings.checkpoint_dir / "active.json").read_text())[TASK]
    assert client.checkpoints().active[TASK] == on_disk
    client.activate("v1")


def test_requests_name_their_version_concurrently(client, cloud, server):
    """Two users on two versions at once, through one real server: each request's version
    answers it, whatever the other asks meanwhile, and the active version never moves."""
    from concurrent.futures import ThreadPoolExecutor

    from client import BadRequestError, BiAdaptClient, NotFoundError

    def ask(version):
        with BiAdaptClient(server.url, token=TOKEN, timeout=60) as own:
            return own.propose(cloud, TASK, n_samples=4, top_k=2, seed=3, version=version)

    alone = {v: ask(v) for v in ("v1", "v2")}
    assert [alone[v].version for v in ("v1", "v2")] == ["v1", "v2"]
    assert not np.array_equal(alone["v1"].actions[0].R1, alone["v2"].actions[0].R1), "two different models answer"
    with ThreadPoolExecutor(4) as pool:
        asked = ["v1", "v2"] * 6
        answers = list(pool.map(ask, asked))
    for version, answer in zip(asked, answers, strict=True):
        assert answer.version == version
        assert np.array_equal(answer.actions[0].R1, alone[version].actions[0].R1) and np.array_equal(
            answer.actions[1].p2, alone[version].actions[1].p2
        )
    default = client.propose(cloud, TASK, n_samples=4, top_k=2, seed=3)
    assert default.version == "v1" and np.array_equal(default.actions[0].R1, alone["v1"].actions[0].R1)
    assert client.checkpoints().active == {TASK: "v1"}, "naming a version activates nothing"
    mapped = client.map_observation(observation(), TASK, k=1, version="v2")
    assert mapped.version == "v2" and mapped.pairs

    with pytest.raises(NotFoundError) as unknown:
        client.propose(cloud, TASK, n_samples=4, top_k=1, version="no-such-version")
    assert unknown.value.field == "version" and "no-such-version" in str(unknown.value)
    with pytest.raises(NotFoundError) as unknown_map:
        client.map_observation(observation(), TASK, k=1, version="no-such-version")
    assert unknown_map.value.field == "version"
    other_task = next(t for t in TASK_NAMES if t != TASK)
    add_version(
        VersionStore(server.settings.checkpoint_dir, sweep=False), "other-task", tiny_model(task=other_task, seed=4)
    )
    try:
        with pytest.raises(BadRequestError) as wrong_task:
            client.propose(cloud, TASK, n_samples=4, top_k=1, version="other-task")
        assert wrong_task.value.field == "version" and other_task in str(wrong_task.value)
    finally:
        client.delete_checkpoint("other-task")
