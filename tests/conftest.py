"""Fixtures shared across test folders: one simulation environment, and tiny served models.
The suite's own rules (tiers by marker, no unlisted skips in CI) are in ``suite_rules.py``."""

from contextlib import contextmanager

import numpy as np
import pytest

import sim_harness  # noqa: F401  (selects the CPU Vulkan driver before SAPIEN starts)
from biadapt.openmp import prefer_passive_waiting

prefer_passive_waiting()  # as the biadapt command does, before any test imports torch (none of the above does)

pytest_plugins = ["pytester", "suite_rules"]


@pytest.fixture(scope="session")
def env():
    """One environment for the session: its renderer compiles shaders once (seconds)."""
    from sim_harness.env import BimanualEnv

    environment = BimanualEnv()
    yield environment
    environment.close()


@pytest.fixture(scope="session")
def tiny_server(env):
    """A factory: ``with tiny_server(root, task) as (url, token)`` serves an untrained small
    checkpoint and a one-source supporting set (a pen render with the heuristic's contacts)
    on a real local server."""
    torch = pytest.importorskip("torch")  # the tests build checkpoints; the harness never imports torch
    from biadapt.observation import project
    from models import PerceptionConfig, PerceptionModel, PointNet2Config, save_checkpoint
    from models.correspondence import Source, SupportingSet
    from sim_harness.oracle import oracle_actions
    from sim_harness.serving import local_server

    @contextmanager
    def serve(root, task="uncapping"):
        torch.manual_seed(0)
        config = PerceptionConfig(
            task=task,
            n_points=256,
            hidden=32,
            z_dim=8,
            point_dim=16,
            rot_dim=16,
            backbone=PointNet2Config(
                npoints=(128, 64, 16, 8),
                nsample=8,
                sa_channels=((16, 16), (16, 32), (32, 32), (32, 32)),
                fp_channels=((32,), (32,), (32,), (32,)),
                feat_dim=32,
            ),
        )
        save_checkpoint(PerceptionModel(config), root / "ckpt", {"note": "untrained, for plumbing"})
        observation, _ = env.reset(seed=5, options={"object": "pen-1", "task": task})
        uv = [
            np.round(project(a.point[None], observation.intrinsics, observation.cam_to_world)[0]).astype(int)
            for a in oracle_actions(env)
        ]
        SupportingSet(task, [Source.from_observation(observation, uv[0], uv[1], "pen-1-s5")]).save(
            root / "support" / task
        )
        with local_server([root / "ckpt"], root / "support") as served:
            yield served

    return serve
