"""The harness reaches learned models only over HTTP: a real server, real checkpoints."""

import pytest

from client import BiAdaptClient
from sim_harness.evaluate import PolicySpec, evaluate

TASK = "uncapping"


@pytest.fixture(scope="module")
def served(tmp_path_factory, tiny_server):
    with tiny_server(tmp_path_factory.mktemp("remote"), TASK) as (url, _):
        yield url


@pytest.mark.parametrize("policy", ["ours", "dualafford"])
def test_eval_runs_through_the_server(served, policy):
    result = evaluate(PolicySpec(policy, served), TASK, "novel-unseen", 2)
    assert result["episodes"] == 2 and len(result["results"]) == 2
    for episode in result["results"]:
        assert isinstance(episode["valid"], bool) and isinstance(episode["success"], bool)
    with BiAdaptClient(served) as client:
        assert client.checkpoints().active == {TASK: "local-0"}
