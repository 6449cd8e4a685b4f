"""What the server remembers: named versions, /map answers and targets' descriptions, least
recently used first out, and a remembered /map answer only for a request that would be
mapped the same way."""

import numpy as np
import pytest

from biadapt.lru import Lru

from service_helpers import TASK, observation


def test_lru_drops_the_least_recently_used():
    kept: Lru[str, int] = Lru(2)
    kept.put("a", 1)
    kept.put("b", 2)
    assert kept.get("a") == 1  # "a" is now the most recent
    kept.put("c", 3)
    assert kept.get("b") is None and kept.get("a") == 1 and kept.get("c") == 3
    assert kept.get_or_compute("a", lambda: 99) == 1
    assert kept.get_or_compute("d", lambda: 4) == 4 and list(kept.keys()) == ["a", "d"]


def test_lru_of_size_zero_keeps_nothing():
    kept: Lru[str, int] = Lru(0)
    calls = []
    for _ in range(2):
        assert kept.get_or_compute("a", lambda: calls.append(1) or 7) == 7
    assert len(calls) == 2 and len(kept) == 0
    with pytest.raises(ValueError):
        Lru(-1)


def _pairs(result):
    return [(p.source_id, tuple(p.uv1), tuple(p.uv2), tuple(p.p1), tuple(p.p2)) for p in result.pairs]


def test_map_answers_are_remembered_per_request_and_sources(client, server):
    answers, descriptions = server.app.state.engine.map_answers, server.app.state.engine.descriptions
    target = observation("syn-pliers", seed=21, angle=0.3)
    before, described_before = len(answers), len(descriptions)
    first = client.map_observation(target, TASK, k=2, seed=5)
    again = client.map_observation(target, TASK, k=2, seed=5)
    other_version = client.map_observation(target, TASK, k=2, seed=5, version="v2")
    assert len(answers) == before + 1, "one mapping for three equal requests on the same supporting set"
    assert _pairs(first) == _pairs(again) == _pairs(other_version)
    assert (first.version, other_version.version) == ("v1", "v2"), "each answer names its own version"
    assert np.array_equal(first.points, other_version.points)

    client.map_observation(target, TASK, k=2, seed=6)
    client.map_observation(target, TASK, k=1, seed=5)
    assert len(answers) == before + 3, "another seed or k is mapped anew"
    assert len(descriptions) == described_before + 1, "... from the target's one description"
