"""The suite's own rules, a pytest plugin loaded by ``tests/conftest.py`` (docs/testing.md):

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

import pytest
import sapien

TIER_MARKERS = ("scene", "server", "subprocess")
# A served store runs /adapt jobs in worker processes; tiny_server is a subprocess serving a render.
FIXTURE_TIERS = {
    "env": ("scene",),
    "tiny_server": TIER_MARKERS,
    "server": ("server", "subprocess"),
    "client": ("server", "subprocess"),
    "anonymous": ("server", "subprocess"),
}
# nodeid prefix -> why a skip there is expected even in CI (a CUDA-only test would go here).
ALLOWED_SKIPS: dict[str, str] = {
    "tests/assets/test_partnet.py::test_real_folders_import_or_are_refused_with_a_reason": "PartNet-Mobility cannot be "
    "redistributed: a CI machine without a copy at ../shared/data (or BIADAPT_PARTNET_DIR) has none",
    "tests/models/test_models_device.py::test_train_propose_and_checkpoint_on_cuda": "needs a CUDA device",
}


def pytest_sessionstart(session):
    """Matplotlib lists the machine's fonts with ``fc-list`` (a subprocess) the first time it is
    imported there and caches them. Done here, before any test's guard, an unmarked test that
    draws a figure does not fail on a fresh machine only (as it did on one, with no font cache)."""
    import matplotlib.font_manager  # noqa: F401


def pytest_collection_modifyitems(items):
    for item in items:
        for fixture, markers in FIXTURE_TIERS.items():
            if fixture in item.fixturenames:
                for marker in markers:
                    item.add_marker(marker)


def _refuse(marker: str, what: str):
    def refused(*args, **kwargs):
        raise RuntimeError(f"this test {what}: mark it @pytest.mark.{marker} (tests/suite_rules.py, docs/testing.md)")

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
            patch.setattr(
                multiprocessing.process.BaseProcess, "start", _refuse("subprocess", "starts a worker process")
            )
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
    report.longrepr = (
        f"skipped in CI, and not in ALLOWED_SKIPS (tests/suite_rules.py): {reason}\n"
        "fix what it needs or list it there with the reason"
    )
