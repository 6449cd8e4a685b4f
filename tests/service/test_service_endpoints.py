"""Every endpoint's happy path, through the client, against the real server."""

import asyncio

import numpy as np
import pytest
import torch

from biadapt.rotations import quat_to_matrix
from client import AsyncBiAdaptClient, InteractionRecord, UnavailableError, explicit_source
from models.correspondence import get_backbone
from models.device import resolve_device

from service_helpers import TASK, TOKEN, observation

BACKBONE = get_backbone("geometric").label


def test_health_ready_and_metrics(client):
    assert client.healthz()["status"] == "ok"
    ready = client.readyz()
    assert ready["ready"] and ready["active"] == {TASK: "v1"} and ready["backbone"] == BACKBONE
    assert ready["device"] == client.healthz()["device"] == str(resolve_device("auto"))  # BIADAPT_DEVICE's default
    client.propose(observation().points, TASK, n_samples=4, top_k=1)
    text = client.metrics()
    assert 'biadapt_requests_total{method="POST",route="/propose",status="200"}' in text
    assert f'biadapt_active_version{{task="{TASK}",version="v1"}} 1.0' in text


def test_propose_ranked_actions(client, cloud):
    result = client.propose(cloud, TASK, n_samples=8, top_k=3, seed=1)
    assert result.version == "v1" and result.backbone == BACKBONE and len(result.actions) == 3
    scores = [a.score for a in result.actions]
    assert scores == sorted(scores, reverse=True)
    for a in result.actions:
        for r, q in ((a.R1, a.q1), (a.R2, a.q2)):
            assert np.allclose(r.T @ r, np.eye(3), atol=1e-5)
            assert np.allclose(quat_to_matrix(q), r, atol=1e-6)
        assert a.pull1.shape == (3,) and a.candidate_index is None
    again = client.propose(cloud, TASK, n_samples=8, top_k=3, seed=1)
    assert np.array_equal(again.actions[0].R1, result.actions[0].R1), "same seed, same answer"


def test_map_then_propose_on_candidates(client):
    target = observation()
    mapped = client.map_observation(target, TASK, k=1)
    assert mapped.version == "v1" and len(mapped.pairs) == 1 and mapped.points is None
    pair = mapped.pairs[0]
    assert np.allclose(pair.p1, target.points[pair.point_index1]) and pair.source_id == "src"
    proposed = client.propose(target.points, TASK, candidates=mapped.pairs, n_samples=4, top_k=1)
    assert proposed.actions[0].candidate_index == 0
    assert np.allclose(proposed.actions[0].p1, pair.p1, atol=1e-6)


def test_map_builds_cloud_from_depth_and_takes_explicit_sources(client):
    target, src = observation(), observation("syn-scissors", seed=5, angle=1.0)
    kp = src.meta["keypoints_px"]
    source = explicit_source(
        src.rgb, src.depth, src.intrinsics, src.part_mask, kp["base_grip"], kp["moving_grip"], "mine"
    )
    result = client.map(
        TASK, target.rgb, target.depth, target.intrinsics, target.cam_to_world, mask=target.mask, k=1, sources=[source]
    )
    assert result.pairs[0].source_id == "mine" and result.points.shape == (4096, 3)
    assert np.allclose(result.pairs[0].p2, result.points[result.pairs[0].point_index2])


def test_map_reports_its_candidates_and_their_spread(client):
    target = observation()
    mapped = client.map_observation(target, TASK, k=4, perturbations=2, seed=3)
    assert [p.perturbation for p in mapped.pairs] == [0, 1, 2]  # the set holds one image: one mapped pair
    assert mapped.spread["n_candidates"] == 3 and mapped.spread["n_sources"] == 1
    assert 0 < mapped.spread["min_distance_m"] <= mapped.spread["median_distance_m"]
    assert client.map_observation(target, TASK, k=4).spread == {
        "n_candidates": 1,
        "n_sources": 1,
        "median_distance_m": None,
        "min_distance_m": None,
    }


def test_map_without_supporting_set_is_503(client):
    target = observation()
    with pytest.raises(UnavailableError, match="no supporting set for task 'opening'"):
        client.map_observation(target, "opening", k=1)


def test_checkpoint_listing_show_save_export_import_delete(client, cloud):
    listing = client.checkpoints()
    assert listing.active == {TASK: "v1"} and {"v1", "v2"} <= {v.name for v in listing.versions}
    shown = client.checkpoint("v1").checkpoint
    assert shown.is_active and shown.task == TASK and shown.meta["format"] == "biadapt-perception"

    saved = client.save_checkpoint("v1-snapshot", TASK, note="before experiments").checkpoint
    assert saved.meta["saved_from"] == "v1" and saved.meta["note"] == "before experiments" and not saved.is_active

    bundle = client.export_checkpoint("v2")
    imported = client.import_checkpoint(bundle, "v2-copy").checkpoint
    assert imported.meta["config"] == client.checkpoint("v2").checkpoint.meta["config"]
    client.activate("v2-copy")
    copy_answer = client.propose(cloud, TASK, n_samples=4, top_k=1)
    client.activate("v2")
    assert np.array_equal(client.propose(cloud, TASK, n_samples=4, top_k=1).actions[0].R1, copy_answer.actions[0].R1)
    client.activate("v1")

    for name in ("v1-snapshot", "v2-copy"):
        remaining = client.delete_checkpoint(name)
        assert name not in {v.name for v in remaining.versions}


def test_async_client(server, cloud):
    async def main():
        async with AsyncBiAdaptClient(server.url, token=TOKEN, timeout=60) as c:
            health, result = await asyncio.gather(c.healthz(), c.propose(cloud, TASK, n_samples=4, top_k=2))
            listing = await c.checkpoints()
            return health, result, listing

    health, result, listing = asyncio.run(main())
    assert health["status"] == "ok" and len(result.actions) == 2 and listing.active[TASK] == result.version


def test_adapt_job_produces_and_activates_a_version(client, cloud):
    base = client.propose(cloud, TASK, n_samples=4, top_k=4)
    trials = [InteractionRecord(cloud, a.p1, a.R1, a.p2, a.R2, success=i % 2 == 0) for i, a in enumerate(base.actions)]
    job = client.adapt("syn-pliers", TASK, trials, steps=5, lr=1e-3, name="adapted-small")
    assert job.status in ("queued", "running", "succeeded") and job.base_version == "v1"
    done = client.wait_adapt(job.job_id, timeout=120)
    assert done.result_version == "adapted-small" and done.activated and done.progress == 1.0
    assert client.checkpoints().active[TASK] == "adapted-small"
    meta = client.checkpoint("adapted-small").checkpoint.meta
    assert meta["parent"] == "v1" and meta["n_interactions"] == 4 and meta["adapted_on"] == "syn-pliers"
    assert meta["regulariser"] == "anchor" and set(meta["critics"]) == {"interactions_before", "interactions_after"}
    assert (
        meta["critics"]["interactions_before"]["n"] == 4 and 0 <= meta["critics"]["interactions_after"]["c1_auc"] <= 1
    )


def test_adapt_takes_the_recipe_invalid_trials_and_validation(client, cloud):
    base = client.propose(cloud, TASK, n_samples=4, top_k=4, orientations=2)
    assert len({a.candidate_index for a in base.actions}) < len(base.actions)  # two orientations of one contact
    trials = [
        InteractionRecord(cloud, a.p1, a.R1, a.p2, a.R2, success=i == 0, valid=i != 1)
        for i, a in enumerate(base.actions)
    ]
    job = client.adapt(
        "syn-pliers",
        TASK,
        trials,
        steps=3,
        lr=1e-3,
        name="adapted-l2",
        activate=False,
        recipe={"regulariser": "l2", "reg_weight": 0.5, "invalid_negatives": False, "push_weight": 0.1},
        validation=trials[:3],
    )
    client.wait_adapt(job.job_id, timeout=120)
    meta = client.checkpoint("adapted-l2").checkpoint.meta
    assert (
        meta["regulariser"],
        meta["reg_weight"],
        meta["invalid_negatives"],
        meta["push_weight"],
        meta["n_invalid"],
    ) == ("l2", 0.5, False, 0.1, 1)
    assert meta["critics"]["validation_before"]["n"] == 3 and meta["critics"]["validation_after"]["n_successes"] == 1
    client.delete_checkpoint("adapted-l2")


def test_serve_refuses_a_device_it_cannot_have(tmp_path):
    """``biadapt serve --device`` (BIADAPT_DEVICE) is checked before the port is bound."""
    import typer
    from typer.testing import CliRunner

    from service.cli import register

    app = typer.Typer()
    register(app, typer.Typer())
    app.command("unused")(lambda: None)  # two commands, so typer keeps the command name
    res = CliRunner().invoke(app, ["serve", "--checkpoint-dir", str(tmp_path), "--device", "cpu", "--amp"])
    assert res.exit_code == 2 and "needs a CUDA device" in res.output
    res = CliRunner().invoke(app, ["serve", "--checkpoint-dir", str(tmp_path), "--device", "gpu"])
    assert res.exit_code == 2 and "invalid setting device" in res.output
    if not torch.cuda.is_available():
        res = CliRunner().invoke(app, ["serve", "--checkpoint-dir", str(tmp_path), "--device", "cuda"])
        assert res.exit_code == 2 and "torch sees no CUDA device" in res.output
