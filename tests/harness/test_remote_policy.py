"""The harness reaches learned models only over HTTP: a real server, real checkpoints."""

import numpy as np
import pytest

from client import BiAdaptClient
from sim_harness.evaluate import PolicySpec, evaluate
from sim_harness.heuristic import heuristic_actions
from sim_harness.serving import local_server

TASK = "uncapping"


@pytest.fixture(scope="module")
def served(tmp_path_factory, env):
    torch = pytest.importorskip("torch")  # the test builds a checkpoint; the harness itself never imports torch
    from models import PerceptionConfig, PerceptionModel, PointNet2Config, save_checkpoint
    from models.correspondence import Source, SupportingSet

    root = tmp_path_factory.mktemp("remote")
    torch.manual_seed(0)
    config = PerceptionConfig(task=TASK, n_points=256, hidden=32, z_dim=8, point_dim=16, rot_dim=16,
                              backbone=PointNet2Config(npoints=(128, 64, 16, 8), nsample=8,
                                                       sa_channels=((16, 16), (16, 32), (32, 32), (32, 32)),
                                                       fp_channels=((32,), (32,), (32,), (32,)), feat_dim=32))
    save_checkpoint(PerceptionModel(config), root / "ckpt", {"note": "untrained, for plumbing"})
    # One supporting-set source: a training-category render with the heuristic's contacts.
    observation, _ = env.reset(seed=5, options={"object": "pen-1", "task": TASK})
    first, second = heuristic_actions(env)
    uv = [np.round(_project(observation, a.point)).astype(int) for a in (first, second)]
    SupportingSet(TASK, [Source.from_observation(observation, uv[0], uv[1], "pen-1-s5")]).save(root / "support" / TASK)
    with local_server([root / "ckpt"], root / "support") as (url, token):
        yield url


def _project(observation, point):
    from biadapt.observation import project

    return project(np.asarray(point)[None], observation.intrinsics, observation.cam_to_world)[0]


@pytest.mark.parametrize("policy", ["ours", "dualafford"])
def test_eval_runs_through_the_server(served, policy):
    result = evaluate(PolicySpec(policy, served), TASK, "novel-unseen", 2)
    assert result["episodes"] == 2 and len(result["results"]) == 2
    for episode in result["results"]:
        assert isinstance(episode["valid"], bool) and isinstance(episode["success"], bool)
    with BiAdaptClient(served) as client:
        assert client.checkpoints().active == {TASK: "local-0"}
