"""Fixtures shared across test folders (one simulation environment, tiny served models), and
the suite's own rules (docs/testing.md):

- Tiers: a test that builds a SAPIEN scene is marked ``scene``, one that starts a server
  ``server``, one that starts a subprocess or worker process ``subprocess`` (by hand, or here
  from the fixtures it uses). ``make test-fast`` runs the rest; an unmarked test that tries
  one of those fails, naming the marker it needs.
- With ``CI`` set, a skip fails the run unless ``ALLOWED_SKIPS`` lists it with its reason.
"""

import multiprocessing.process
import os
import socket
import subprocess
from contextlib import contextmanager

import numpy as np
import pytest
import sapien

import sim_harness  # noqa: F401  (selects the CPU Vulkan driver before SAPIEN starts)

TIER_MARKERS = ("scene", "server", "subprocess")
# A served store runs /adapt jobs in worker processes; tiny_server is a subprocess serving a render.
FIXTURE_TIERS = {"env": ("scene",), "tiny_server": TIER_MARKERS, "server": ("server", "subprocess"),
                 "client": ("server", "subprocess"), "anonymous": ("server", "subprocess")}
# nodeid prefix -> why a skip there is expected even in CI (none today: this machine has the
# PartNet copies, Vulkan and every extra; a CUDA-only test would go here).
ALLOWED_SKIPS: dict[str, str] = {}


def pytest_collection_modifyitems(items):
    for item in items:
        for fixture, markers in FIXTURE_TIERS.items():
            if fixture in item.fixturenames:
                for marker in markers:
                    item.add_marker(marker)


def _refuse(marker: str, what: str):
    def refused(*args, **kwargs):
        raise RuntimeError(f"this test {what}: mark it @pytest.mark.{marker} (tests/conftest.py, docs/testing.md)")

    return refused


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item):
    with _tier_guard(item):
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    with _tier_guard(item):
        return (yield)


@contextmanager
def _tier_guard(item):
    """While an unmarked test (or its fixtures) runs, the things its markers would name fail."""
    marked = {m.name for m in item.iter_markers() if m.name in TIER_MARKERS}
    with pytest.MonkeyPatch.context() as patch:
        if "scene" not in marked:
            patch.setattr(sapien, "Scene", _refuse("scene", "builds a SAPIEN scene"))
        if "server" not in marked:
            patch.setattr(socket.socket, "listen", _refuse("server", "starts a server (listens on a socket)"))
        if "subprocess" not in marked:
            patch.setattr(subprocess.Popen, "__init__", _refuse("subprocess", "starts a subprocess"))
            patch.setattr(multiprocessing.process.BaseProcess, "start", _refuse("subprocess", "starts a worker process"))
        yield


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    if report.skipped and os.environ.get("CI") and not hasattr(report, "wasxfail"):
        _fail_unlisted_skip(report, item.nodeid)
    return report


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(collector):
    report = yield
    if report.skipped and os.environ.get("CI"):  # a whole module skipped (importorskip at its top)
        _fail_unlisted_skip(report, collector.nodeid)
    return report


def _fail_unlisted_skip(report, nodeid: str) -> None:
    if any(nodeid.startswith(prefix) for prefix in ALLOWED_SKIPS):
        return
    reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
    report.outcome = "failed"
    report.longrepr = (f"skipped in CI, and not in ALLOWED_SKIPS (tests/conftest.py): {reason}\n"
                       "fix what it needs or list it there with the reason")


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
        config = PerceptionConfig(task=task, n_points=256, hidden=32, z_dim=8, point_dim=16, rot_dim=16,
                                  backbone=PointNet2Config(npoints=(128, 64, 16, 8), nsample=8,
                                                           sa_channels=((16, 16), (16, 32), (32, 32), (32, 32)),
                                                           fp_channels=((32,), (32,), (32,), (32,)), feat_dim=32))
        save_checkpoint(PerceptionModel(config), root / "ckpt", {"note": "untrained, for plumbing"})
        observation, _ = env.reset(seed=5, options={"object": "pen-1", "task": task})
        uv = [np.round(project(a.point[None], observation.intrinsics, observation.cam_to_world)[0]).astype(int)
              for a in oracle_actions(env)]
        SupportingSet(task, [Source.from_observation(observation, uv[0], uv[1], "pen-1-s5")]).save(root / "support" / task)
        with local_server([root / "ckpt"], root / "support") as served:
            yield served

    return serve
