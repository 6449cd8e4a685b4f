"""A real uvicorn on a free loopback port, serving a store that holds two small real
checkpoints (built through models' own API), plus a supporting set for one task."""

from __future__ import annotations

import numpy as np
import pytest

from client import BiAdaptClient
from models.correspondence import SupportingSet
from service.local import LocalServer
from service.settings import ServiceSettings
from service.store import VersionStore

from service_helpers import TASK, TOKEN, add_version, observation, source_of, tiny_model


@pytest.fixture(scope="session")
def server(tmp_path_factory) -> LocalServer:
    root = tmp_path_factory.mktemp("service")
    store = VersionStore(root / "store")
    add_version(store, "v1", tiny_model(seed=1), activate=True)
    add_version(store, "v2", tiny_model(seed=2))
    SupportingSet(TASK, [source_of(observation("syn-scissors", seed=3, angle=0.0))]).save(root / "support" / TASK)
    settings = ServiceSettings(
        port=0,
        token=TOKEN,
        checkpoint_dir=root / "store",
        supporting_set_dir=root / "support",
        max_body_bytes=2 * 2**20,
        torch_threads=1,
    )
    with LocalServer(settings) as running:
        yield running


@pytest.fixture(autouse=True)
def store_as_it_was(request):
    """A test on the shared server leaves it as it found it, pass or fail (a fixture's teardown
    runs either way): the same active versions, and none of the versions it added."""
    if "server" not in request.fixturenames:
        yield
        return
    server = request.getfixturevalue("server")
    with BiAdaptClient(server.url, token=TOKEN, timeout=60) as admin:
        before = admin.checkpoints()
        yield
        after = admin.checkpoints()
        for task, version in before.active.items():
            if after.active.get(task) != version:
                admin.activate(version)
        for name in {v.name for v in after.versions} - {v.name for v in before.versions}:
            admin.delete_checkpoint(name)


@pytest.fixture()
def client(server) -> BiAdaptClient:
    with BiAdaptClient(server.url, token=TOKEN, timeout=60) as c:
        yield c


@pytest.fixture()
def anonymous(server) -> BiAdaptClient:
    with BiAdaptClient(server.url, timeout=60) as c:
        yield c


@pytest.fixture()
def cloud() -> np.ndarray:
    return observation().points
