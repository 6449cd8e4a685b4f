"""Rehearsal through /adapt: a version's rehearsal sample travels in its bundle and is checked
on import, /adapt with rehearsal_weight > 0 learns from it (the weights differ from the same
fine-tune without it), the result and a saved copy inherit it, and a base without one is
refused before anything is stored."""

import numpy as np
import pytest
from safetensors.numpy import load

from biadapt.checkpoint_layout import MODEL_FILE, REHEARSAL_FILE
from biadapt.rotations import random_rotation
from client import BadRequestError, InteractionRecord
from contract.bundle import pack_bundle, pack_checkpoint_dir
from models import Interaction, save_checkpoint
from models.data import interactions_to_set
from models.rehearsal import save_rehearsal
from service.store import VersionStore

from service_helpers import TASK, observation, tiny_model


def _sample(task: str = TASK):
    """Offline-like trials of ``task``: random action pairs on three observations, half successes."""
    rng = np.random.default_rng(0)
    trials = []
    for seed in range(3):
        points = observation("syn-scissors", seed=seed).points
        for k in range(4):
            i, j = rng.integers(0, len(points), 2)
            trials.append(
                Interaction(points, task, points[i], random_rotation(rng), points[j], random_rotation(rng), k % 2 == 0)
            )
    return interactions_to_set(trials, task)


def _bundle(tmp_path, sample=None) -> bytes:
    folder = tmp_path / "ckpt"
    save_checkpoint(tiny_model(seed=3), folder, {"note": "rehearsal test"})
    if sample is not None:
        save_rehearsal(sample, folder)
    return pack_checkpoint_dir(folder)


def _weights(client, name: str) -> dict:
    return load(VersionStore.read_bundle(client.export_checkpoint(name))[MODEL_FILE])


def _trials(client, cloud) -> list[InteractionRecord]:
    a = client.propose(cloud, TASK, n_samples=4, top_k=1, version="v1").actions[0]
    return [InteractionRecord(cloud, a.p1, a.R1, a.p2, a.R2, ok) for ok in (True, False)]


def test_adapt_rehearses_the_base_versions_sample_and_the_result_inherits_it(client, cloud, tmp_path):
    imported = client.import_checkpoint(_bundle(tmp_path, _sample()), "with-sample").checkpoint
    assert imported.rehearsal and not client.checkpoint("v1").checkpoint.rehearsal
    assert REHEARSAL_FILE in VersionStore.read_bundle(client.export_checkpoint("with-sample"))

    trials = _trials(client, cloud)
    for name, weight in (("plain", 0.0), ("rehearsed", 1.0)):
        job = client.adapt(
            "syn-pliers",
            TASK,
            trials,
            steps=3,
            lr=1e-2,
            name=name,
            activate=False,
            base="with-sample",
            recipe={"regulariser": "none", "rehearsal_weight": weight},
        )
        client.wait_adapt(job.job_id, timeout=120)
    rehearsed = client.checkpoint("rehearsed").checkpoint
    assert rehearsed.rehearsal and rehearsed.meta["rehearsal_weight"] == 1.0
    plain, with_rehearsal = _weights(client, "plain"), _weights(client, "rehearsed")
    changed = [k for k in plain if not np.array_equal(plain[k], with_rehearsal[k])]
    assert changed, "rehearsal changed no weight"

    client.activate("rehearsed")
    try:
        saved = client.save_checkpoint("rehearsed-saved", TASK).checkpoint
    finally:
        client.activate("v1")
    assert saved.rehearsal
    bundles = [VersionStore.read_bundle(client.export_checkpoint(n)) for n in ("rehearsed", "rehearsed-saved")]
    assert bundles[0][REHEARSAL_FILE] == bundles[1][REHEARSAL_FILE]


def test_adapt_refuses_rehearsal_without_a_sample_and_stores_nothing(client, cloud):
    before = {v.name for v in client.checkpoints().versions}
    with pytest.raises(BadRequestError, match="holds none") as err:
        client.adapt(
            "syn-pliers", TASK, _trials(client, cloud), steps=1, name="no-sample", recipe={"rehearsal_weight": 1.0}
        )
    assert err.value.field == "rehearsal_weight"
    assert {v.name for v in client.checkpoints().versions} == before


def test_an_import_with_a_sample_of_another_task_or_a_broken_one_is_refused(client, tmp_path):
    before = {v.name for v in client.checkpoints().versions}
    with pytest.raises(BadRequestError, match="rehearsal sample is for 'opening'"):
        client.import_checkpoint(_bundle(tmp_path / "a", _sample("opening")), "wrong-task")
    files = VersionStore.read_bundle(_bundle(tmp_path / "b", _sample()))
    files[REHEARSAL_FILE] = files[REHEARSAL_FILE][:100]
    with pytest.raises(BadRequestError, match="rehearsal sample cannot be loaded"):
        client.import_checkpoint(pack_bundle(files), "broken")
    assert {v.name for v in client.checkpoints().versions} == before
