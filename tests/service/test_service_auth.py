"""Bearer token on /adapt and on every checkpoint call that changes state; reads are open."""

import numpy as np
import pytest

from client import AuthError, BiAdaptClient, InteractionRecord
from service.local import LocalServer
from service.settings import ServiceSettings

from service_helpers import TASK, observation

CHANGES = {
    "activate": lambda c: c.activate("v2"),
    "delete": lambda c: c.delete_checkpoint("v2"),
    "save": lambda c: c.save_checkpoint("snap", TASK),
    "import": lambda c: c.import_checkpoint(b"", "imported"),
    "export": lambda c: c.export_checkpoint("v2"),
    "adapt": lambda c: c.adapt(
        "syn-pliers",
        TASK,
        [InteractionRecord(observation().points, np.zeros(3), np.eye(3), np.zeros(3), np.eye(3), True)],
        steps=1,
    ),
}


@pytest.mark.parametrize("call", CHANGES.values(), ids=CHANGES.keys())
def test_state_changes_need_the_right_token(server, call):
    with BiAdaptClient(server.url) as anonymous, BiAdaptClient(server.url, token="wrong") as wrong:
        with pytest.raises(AuthError) as missing:
            call(anonymous)
        assert missing.value.status == 401 and "Bearer" in missing.value.message
        with pytest.raises(AuthError) as bad:
            call(wrong)
        assert bad.value.status == 403 and "wrong bearer token" in bad.value.message
        assert anonymous.checkpoints().active[TASK] == "v1"
        assert {"v1", "v2"} <= {v.name for v in anonymous.checkpoints().versions}


def test_reads_need_no_token(anonymous):
    assert anonymous.checkpoint("v1").checkpoint.is_active
    assert anonymous.propose(observation().points, TASK, n_samples=2, top_k=1).version == "v1"


@pytest.mark.server
def test_without_a_configured_token_changes_are_refused(tmp_path):
    settings = ServiceSettings(port=0, checkpoint_dir=tmp_path)
    assert settings.host == "127.0.0.1"
    with LocalServer(settings) as server, BiAdaptClient(server.url, token="anything") as c:
        with pytest.raises(AuthError, match="no token"):
            c.activate("v1")
