"""Supporting set from a real offline-dataset folder; on-disk round trip; feature cache."""

from __future__ import annotations

import json

import numpy as np
import pytest

from biadapt.observation import Observation
from models.correspondence import SupportingSet, candidate_spread, get_backbone, map_contacts
from models.correspondence.synthetic import synthetic_observation

from synthetic_dataset import write_dataset


def test_build_keeps_successes_of_the_task_and_round_trips(tmp_path):
    write_dataset(tmp_path / "data")
    ss = SupportingSet.build([tmp_path / "data"], "unfolding")
    assert len(ss) == 6 and {s.source_id for s in ss.sources} == {f"o{i}-{j}" for i in range(3) for j in (0, 2)}
    ss.save(tmp_path / "set")
    loaded = SupportingSet.load(tmp_path / "set")
    assert loaded.task == "unfolding" and loaded.fingerprint == ss.fingerprint
    with np.load(tmp_path / "set" / "images.npz") as z:
        assert z["rgb"].shape[0] == 3  # each observation stored once
    a, b = ss.sources[3], loaded.sources[3]
    np.testing.assert_array_equal(a.rgb, b.rgb)
    np.testing.assert_array_equal(a.uv2, b.uv2)
    np.testing.assert_array_equal(np.where(a.mask > 0, a.depth, 0), b.depth)


def test_feature_cache_is_reused_and_invalidated_by_config(tmp_path, monkeypatch):
    write_dataset(tmp_path / "data")
    SupportingSet.build([tmp_path / "data"], "unfolding").save(tmp_path / "set")
    bb = get_backbone("geometric")
    first = SupportingSet.load(tmp_path / "set").features(bb)
    files = list((tmp_path / "set" / "features").glob("*.safetensors"))
    assert len(files) == 1 and files[0].stem == bb.cache_key

    calls = []
    original = type(bb).describe
    monkeypatch.setattr(type(bb), "describe", lambda self, *a: calls.append(1) or original(self, *a))
    again = SupportingSet.load(tmp_path / "set").features(bb)
    assert calls == []  # read from disk, not recomputed
    np.testing.assert_array_equal(first.contacts, again.contacts)

    other = get_backbone("geometric", coord_scale=0.3)
    assert other.cache_key != bb.cache_key
    changed = SupportingSet.load(tmp_path / "set").features(other)
    assert len(calls) == 3  # once per distinct image
    assert not np.allclose(changed.contacts, first.contacts)
    assert len(list((tmp_path / "set" / "features").glob("*.safetensors"))) == 2


def test_map_from_a_saved_set_retrieves_and_checks_the_task(tmp_path):
    write_dataset(tmp_path / "data")
    SupportingSet.build([tmp_path / "data"], "unfolding").save(tmp_path / "set")
    ss = SupportingSet.load(tmp_path / "set")
    target = synthetic_observation("syn-scissors", angle=0.9, opening=0.55, seed=9)
    pairs = map_contacts(get_backbone("geometric"), target, ss, task="unfolding", k=4, nms_radius=0.0)
    assert len(pairs) == 3 and len({p.source_id.split("-")[0] for p in pairs}) == 3  # one per image: three images
    suppressed = map_contacts(get_backbone("geometric"), target, ss, task="unfolding", k=4, nms_radius=0.03)
    assert 1 <= len(suppressed) < 3 and candidate_spread(suppressed)["n_candidates"] == len(suppressed)
    assert len(suppressed) == 1 or candidate_spread(suppressed)["min_distance_m"] >= 0.03
    assert [p.global_similarity for p in pairs] == sorted((p.global_similarity for p in pairs), reverse=True)
    assert pairs[0].source_id.startswith("o1-")  # opened 0.5 rad at 0.8 rad: closest in shape and pose
    # without the viewpoint prior, the shape alone decides, whatever the in-image rotation
    turned = synthetic_observation("syn-scissors", angle=2.5, opening=0.55, seed=9)
    assert map_contacts(get_backbone("geometric", pose_weight=0.0), turned, ss, k=1)[0].source_id.startswith("o1-")
    kp = target.meta["keypoints_px"]
    assert np.linalg.norm(pairs[0].uv1 - kp["base_grip"]) < 12
    with pytest.raises(ValueError, match="for 'unfolding'"):
        map_contacts(get_backbone("geometric"), target, ss, task="opening")


def test_load_rejects_a_foreign_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="supporting-set build"):
        SupportingSet.load(tmp_path)
    (tmp_path / "supporting_set.json").write_text(json.dumps({"format": "x"}))
    with pytest.raises(ValueError, match="not a biadapt-supporting-set"):
        SupportingSet.load(tmp_path)
    assert isinstance(synthetic_observation(), Observation)
