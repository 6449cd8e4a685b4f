"""The Perception API: checkpoints, determinism, input checks, fine-tuning, the policy."""

import dataclasses
import json

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from biadapt.tasks import pull_direction_world
from models import Interaction, PerceptionConfig, finetune, load_checkpoint, propose, save_checkpoint
from models.networks import PerceptionModel

from models_synthetic import small_config


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return PerceptionModel(small_config()).eval()


@pytest.fixture(scope="module")
def cloud(synthetic_dir):
    with np.load(synthetic_dir / "observations" / "synth-000.npz") as z:
        return z["points"]


def test_checkpoint_round_trip_is_bit_exact(model, tmp_path, cloud):
    save_checkpoint(model, tmp_path / "ck", {"data_fingerprint": "abc", "metrics": {"acc": 1.0}})
    loaded = load_checkpoint(tmp_path / "ck")
    a, b = model.state_dict(), loaded.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    meta = json.loads((tmp_path / "ck" / "meta.json").read_text())
    assert meta["task"] == "opening" and meta["data_fingerprint"] == "abc" and meta["code_version"].startswith("0.1.0+")
    x, y = propose(model, cloud, "opening", seed=3)[0], propose(loaded, cloud, "opening", seed=3)[0]
    assert np.array_equal(x.R1, y.R1) and np.array_equal(x.p2, y.p2) and x.score == y.score


def test_checkpoint_config_mismatch_fails_clearly(model, tmp_path):
    save_checkpoint(model, tmp_path / "ck", {})
    with pytest.raises(ValueError, match="hidden: stored 64, expected 128"):
        load_checkpoint(
            tmp_path / "ck", expected=PerceptionConfig(task="opening", n_points=256, backbone=small_config().backbone)
        )
    meta = json.loads((tmp_path / "ck" / "meta.json").read_text())
    meta["config"]["hidden"] = 32  # the weights say 64
    (tmp_path / "ck" / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="weights do not match its config"):
        load_checkpoint(tmp_path / "ck")
    assert "model.m1.critic.0.weight" not in load_file(str(tmp_path / "ck" / "model.safetensors"))  # no stray prefixes


def test_several_orientations_per_contact_are_separate_actions(model, cloud):
    cands = cloud[np.random.default_rng(1).integers(0, len(cloud), (3, 2))]
    one = propose(model, cloud, "opening", cands, n_samples=8, top_k=10, seed=4)
    three = propose(model, cloud, "opening", cands, n_samples=8, top_k=10, seed=4, orientations=3)
    assert len(one) == 3 and len(three) == 9 and sorted(a.candidate_index for a in three) == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    assert [a.score for a in three] == sorted((a.score for a in three), reverse=True)
    for i in range(3):
        mine = [a for a in three if a.candidate_index == i]
        assert all(np.array_equal(a.p1, cands[i, 0]) and np.array_equal(a.p2, cands[i, 1]) for a in mine)
        assert (
            len({a.R1.tobytes() for a in mine}) == 3
            and max(a.score1 for a in mine) == next(a for a in one if a.candidate_index == i).score1
        )
    with pytest.raises(ValueError, match="orientations"):
        propose(model, cloud, "opening", cands, orientations=0)


def test_seeded_inference_is_deterministic_and_ranked(model, cloud):
    cands = cloud[np.random.default_rng(0).integers(0, len(cloud), (6, 2))]
    a = propose(model, cloud, "opening", cands, n_samples=8, top_k=6, seed=7)
    b = propose(model, cloud, "opening", cands, n_samples=8, top_k=6, seed=7)
    c = propose(model, cloud, "opening", cands, n_samples=8, top_k=6, seed=8)
    assert [x.candidate_index for x in a] == [x.candidate_index for x in b]
    assert all(np.array_equal(x.R1, y.R1) and np.array_equal(x.R2, y.R2) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x.R1, y.R1) for x, y in zip(a, c, strict=True))
    assert [x.score for x in a] == sorted((x.score for x in a), reverse=True)
    for x in a:
        assert np.allclose(x.R1.T @ x.R1, np.eye(3), atol=1e-5) and np.isclose(np.linalg.det(x.R2), 1, atol=1e-5)
        assert np.array_equal(x.p1, cands[x.candidate_index, 0]) and np.allclose(
            x.pull1, pull_direction_world("opening", x.R1)
        )
        assert np.isclose(x.score, x.score1 * x.score2)


def test_affordance_contacts_without_candidates(model, cloud):
    out = propose(model, cloud, "opening", n_samples=4, top_k=3, seed=0)
    assert len(out) == 3 and all(x.candidate_index is None for x in out)
    dist = np.linalg.norm(cloud[None] - out[0].p1[None, :], axis=-1).min()
    assert dist < 1e-5  # a contact on the observed cloud
    extent = np.ptp(cloud, axis=0).max()
    spread = propose(model, cloud, "opening", n_samples=4, top_k=8, seed=0, min_pair_distance=0.3 * extent)
    assert all(np.linalg.norm(x.p1 - x.p2) >= 0.3 * extent - 1e-6 for x in spread)  # room for two hands


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros((100, 2), np.float32), r"shape \(N, 3\)"),
        (np.full((600, 3), np.nan, np.float32), "NaN"),
        (np.zeros((100, 3), np.float32), "at least 256"),
    ],
)
def test_bad_points_raise_clear_errors(model, bad, message):
    with pytest.raises(ValueError, match=message):
        propose(model, bad, "opening")


def test_bad_candidates_task_and_counts_raise(model, cloud):
    with pytest.raises(ValueError, match=r"\(K, 2, 3\)"):
        propose(model, cloud, "opening", candidates=np.zeros((4, 3), np.float32))
    with pytest.raises(ValueError, match="NaN"):
        propose(model, cloud, "opening", candidates=np.full((1, 2, 3), np.nan, np.float32))
    with pytest.raises(ValueError, match="trained for task 'opening'"):
        propose(model, cloud, "capping")
    with pytest.raises(ValueError, match="unknown task"):
        propose(model, cloud, "juggling")


def test_finetune_returns_new_model_and_learns(model, cloud):
    rng = np.random.default_rng(0)
    from biadapt.rotations import random_rotation

    its = [
        Interaction(cloud, "opening", cloud[i], random_rotation(rng), cloud[j], random_rotation(rng), bool(k % 2))
        for k, (i, j) in enumerate(rng.integers(0, len(cloud), (12, 2)))
    ]
    before = {k: v.clone() for k, v in model.state_dict().items()}
    cands = np.stack([np.stack([it.p1, it.p2]) for it in its]).astype(np.float32)
    new = finetune(model, its, steps=60, lr=3e-3, seed=0)
    assert all(torch.equal(before[k], v) for k, v in model.state_dict().items())  # input untouched
    assert torch.equal(new.backbone.head.weight, model.backbone.head.weight)  # backbone frozen
    assert not torch.equal(new.m2.critic[0].weight, model.m2.critic[0].weight)

    def c2(m):  # the critic's probability of the executed pair
        from models.batch import encode_trials
        from models.data import interactions_to_set

        d = interactions_to_set(its, "opening")
        with torch.no_grad():
            e = encode_trials(m, d, torch.arange(len(d)), torch.Generator().manual_seed(0))
            return torch.sigmoid(m.m2.score_logit(e.ctx2, e.r2)).numpy(), d.success.numpy()

    (p_old, y), (p_new, _) = c2(model), c2(new)
    assert np.mean((p_new > 0.5) == (y > 0.5)) > np.mean((p_old > 0.5) == (y > 0.5)) - 1e-9
    assert np.mean((p_new > 0.5) == (y > 0.5)) >= 0.9
    assert len(propose(new, cloud, "opening", cands, top_k=2)) == 2
    with pytest.raises(ValueError, match="for task 'capping'"):
        finetune(
            model,
            [Interaction(cloud, "capping", cloud[0], np.eye(3), cloud[1], np.eye(3), True)],
            steps=1,
            lr=1e-3,
            seed=0,
        )


def test_finetune_on_successes_only_keeps_the_critics_ranking(overfit_model, cloud):
    """Successes alone say nothing about which other orientations are better.  Unanchored,
    the critic learns that everything succeeds and its probabilities saturate, so the
    ranking that inference reads from them is lost; anchored, part of it is kept."""
    from scipy.stats import spearmanr

    from biadapt.rotations import random_rotation
    from models.batch import encode_trials
    from models.data import interactions_to_set

    trained = overfit_model[0]
    rng = np.random.default_rng(1)
    its = [
        Interaction(cloud, "opening", cloud[i], random_rotation(rng), cloud[j], random_rotation(rng), True)
        for i, j in rng.integers(0, len(cloud), (8, 2))
    ]
    d = interactions_to_set(its, "opening")

    def context(m):
        with torch.no_grad():
            return encode_trials(m, d, torch.arange(len(d)), torch.Generator().manual_seed(0)).ctx2

    with torch.no_grad():  # what inference ranks: orientations the proposal samples
        probes = trained.m2.sample(context(trained), 16, torch.Generator().manual_seed(5))

    def c2_at_probes(m):  # probabilities, as propose() ranks them
        with torch.no_grad():
            return (
                torch.sigmoid(m.m2.score_logit(context(m)[:, None].expand(-1, probes.shape[1], -1), probes))
                .flatten()
                .numpy()
            )

    base = c2_at_probes(trained)
    anchored = c2_at_probes(finetune(trained, its, steps=100, lr=1e-3, seed=0))
    free = c2_at_probes(finetune(trained, its, steps=100, lr=1e-3, seed=0, regulariser="none"))
    assert np.ptp(free) < 1e-6  # saturated: every probe scores the same, the ranking is gone
    assert np.ptp(anchored) > 0.05 and spearmanr(base, anchored).statistic > 0.2


def test_recipe_options_pull_push_and_leave_out_invalid_trials(model, cloud):
    """The L2 pull keeps the weights nearer the base; the push moves the proposal's samples
    away from a failed orientation; invalid trials can be left out, and a bad option is
    refused by name."""
    from biadapt.rotations import random_rotation
    from models.batch import encode_trials
    from models.data import interactions_to_set
    from models.rotations import geodesic_distance

    rng = np.random.default_rng(2)
    its = [
        Interaction(
            cloud,
            "opening",
            cloud[i],
            random_rotation(rng),
            cloud[j],
            random_rotation(rng),
            k % 3 == 0,
            valid=k % 3 != 1,
        )
        for k, (i, j) in enumerate(rng.integers(0, len(cloud), (9, 2)))
    ]

    def distance(m):  # how far the trainable weights moved from the base
        return sum(
            float((a - b).detach().square().sum())
            for a, b in zip(m.m2.critic.parameters(), model.m2.critic.parameters(), strict=True)
        )

    free = finetune(model, its, steps=30, lr=3e-3, seed=0, regulariser="none")
    assert distance(
        finetune(model, its, steps=30, lr=3e-3, seed=0, regulariser="l2", reg_weight=10.0)
    ) < 0.5 * distance(free)

    failed = [it for it in its if not it.success]
    d = interactions_to_set(failed, "opening")

    def closeness(m):  # mean geodesic distance of M1's samples to the failed orientations
        with torch.no_grad():
            e = encode_trials(m, d, torch.arange(len(d)), torch.Generator().manual_seed(0))
            samples = m.m1.sample(e.ctx1, 16, torch.Generator().manual_seed(1))
            return float(geodesic_distance(samples, e.r1[:, None].expand_as(samples)).mean())

    pushed = finetune(model, its, steps=30, lr=3e-3, seed=0, regulariser="none", push_weight=5.0, push_margin=2.0)
    assert closeness(pushed) > closeness(free) + 0.05
    valid_only = finetune(model, its, steps=1, lr=1e-3, seed=0, invalid_negatives=False)
    assert valid_only is not model
    with pytest.raises(ValueError, match="all were invalid"):
        finetune(model, [its[1]], steps=1, invalid_negatives=False)
    with pytest.raises(ValueError, match="regulariser"):
        finetune(model, its, steps=1, regulariser="dropout")


def test_rehearsal_keeps_the_critics_ranking_on_the_training_data(overfit_model, synthetic_dir, cloud):
    """Successes alone teach an unregularised critic that everything succeeds; rehearsing
    offline trials of the task in every step keeps it ranking those trials' outcomes."""
    from biadapt.rotations import random_rotation
    from models import load_dataset
    from models.ranking import ranking_metrics

    trained, _, offline = overfit_model
    rng = np.random.default_rng(1)
    its = [
        Interaction(cloud, "opening", cloud[i], random_rotation(rng), cloud[j], random_rotation(rng), True)
        for i, j in rng.integers(0, len(cloud), (8, 2))
    ]
    free = finetune(trained, its, steps=100, lr=1e-3, seed=0, regulariser="none")
    rehearsed = finetune(
        trained,
        its,
        steps=100,
        lr=1e-3,
        seed=0,
        regulariser="none",
        rehearsal=load_dataset(synthetic_dir, "opening"),
        rehearsal_weight=1.0,
    )
    auc = {
        name: ranking_metrics(m, offline)["c2_auc"]
        for name, m in (("base", trained), ("free", free), ("rehearsed", rehearsed))
    }
    assert auc["free"] < 0.6  # saturated (measured: 0.5; base 1.0, rehearsed 0.92)
    assert auc["rehearsed"] > auc["free"] + 0.2 and auc["rehearsed"] > auc["base"] - 0.1
    with pytest.raises(ValueError, match="rehearsal trials are for task"):
        finetune(trained, its, steps=1, rehearsal=dataclasses.replace(offline, task="capping"), rehearsal_weight=1.0)
    with pytest.raises(ValueError, match="rehearsal_batch"):
        finetune(trained, its, steps=1, rehearsal=offline, rehearsal_weight=1.0, rehearsal_batch=0)
