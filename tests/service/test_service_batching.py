"""Dynamic batching of /propose: concurrent requests answered by a batching server are the
very answers of the non-batching one, seeds and versions included.  The non-batching one
keeps each cloud's PointNet++ grouping for the next version: its answers are the same too."""

from collections import Counter
from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np
import pytest

from contract import schemas
from contract.wire import encode_array
from service.local import LocalServer

from service_helpers import TASK, observation


@pytest.fixture(scope="module")
def batching_server(server):
    """The shared server's store, served again with batching on (a wide window, so that
    concurrent requests surely meet) and the same one torch thread."""
    settings = server.settings.model_copy(
        update={"port": 0, "propose_batching": True, "batch_window_ms": 300.0, "max_batch": 4}
    )
    with LocalServer(settings) as running:
        yield running


def _requests() -> list[dict]:
    """Eight requests: different clouds and seeds, two versions, with and without candidates."""
    out = []
    for i in range(8):
        points = observation(seed=i, angle=0.2 * i).points
        candidates = points[np.random.default_rng(i).integers(0, len(points), (3, 2))] if i % 3 == 0 else None
        out.append(
            schemas.ProposeRequest(
                task=TASK,
                points=encode_array(points),
                candidates=None if candidates is None else encode_array(candidates),
                n_samples=6,
                top_k=3,
                seed=100 + i,
                version="v2" if i % 4 == 1 else None,
            ).model_dump(mode="json", exclude_none=True)
        )
    return out


def _answers(url: str, bodies: list[dict]) -> list[dict]:
    def send(body):
        response = httpx.post(url + "/propose", json=body, timeout=120)
        assert response.status_code == 200, response.text
        return response.json()["actions"]

    with ThreadPoolExecutor(len(bodies)) as pool:
        return list(pool.map(send, bodies))


@pytest.mark.server
def test_batched_answers_are_the_unbatched_ones(server, batching_server):
    bodies = _requests()
    unbatched = _answers(server.url, bodies)
    earlier = Counter(batching_server.app.state.engine.batcher.batch_sizes)  # the module's other tests batch too
    batched = _answers(batching_server.url, bodies)
    assert batched == unbatched  # every float, bit for bit (one torch thread: see service/batching.py)
    sizes = Counter(batching_server.app.state.engine.batcher.batch_sizes) - earlier
    assert sum(n * k for n, k in sizes.items()) == len(bodies) and max(sizes) > 1, sizes
    assert server.app.state.engine.batcher is None


@pytest.mark.server
def test_a_failing_request_in_a_batch_fails_alone(batching_server):
    good, bad = _requests()[:2]
    bad = {**bad, "task": "capping"}  # refused before the backbone: its batch goes on without it
    with ThreadPoolExecutor(2) as pool:
        responses = list(
            pool.map(lambda b: httpx.post(batching_server.url + "/propose", json=b, timeout=120), [good, bad])
        )
    assert responses[0].status_code == 200 and responses[1].status_code == 422, responses[1].text


@pytest.mark.server
def test_a_kept_grouping_answers_as_a_fresh_one(server, batching_server):
    """Two versions on one cloud: the second reuses the first's grouping (one entry kept for
    both) and answers as the batching server does, which computes every grouping anew."""
    points = observation(seed=41, angle=1.1).points
    bodies = [
        schemas.ProposeRequest(
            task=TASK, points=encode_array(points), n_samples=6, top_k=3, seed=7, version=version
        ).model_dump(mode="json", exclude_none=True)
        for version in ("v1", "v2")
    ]
    groupings = server.app.state.engine.groupings
    before = set(groupings.keys())
    kept = [_answers(server.url, [body])[0] for body in bodies]
    assert len(set(groupings.keys()) - before) == 1
    assert kept == [_answers(batching_server.url, [body])[0] for body in bodies]
    assert kept[0] != kept[1], "two versions, two answers: the features are each network's own"
