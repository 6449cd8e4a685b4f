"""The OpenAPI document is what the server enforces: Schemathesis (a bounded number of
generated requests per operation, a fixed seed) against a real server on loopback finds no
server error and no response that breaks the schema."""

import os
import subprocess
import sys

import pytest

from biadapt.tasks import TASK_NAMES
from models.correspondence import SupportingSet
from service.local import LocalServer
from service.settings import ServiceSettings
from service.store import VersionStore

from service_helpers import TASK, TOKEN, add_version, observation, source_of, tiny_model

CHECKS = (
    "not_a_server_error",
    "status_code_conformance",
    "content_type_conformance",
    "response_schema_conformance",
    "response_headers_conformance",
    "negative_data_rejection",
    "unsupported_method",
)  # a 405 names the allowed methods in Allow (RFC 9110)


@pytest.fixture()
def schema_server(tmp_path):
    """Every task served (a 503 for a missing model or supporting set is documented, but
    Schemathesis counts every 5xx), so generated requests reach the models."""
    store = VersionStore(tmp_path / "store")
    source = source_of(observation("syn-scissors", seed=3, angle=0.0))
    for task in TASK_NAMES:
        add_version(store, f"{task}-v1", tiny_model(task=task, seed=1), activate=True)
        SupportingSet(task, [source]).save(tmp_path / "support" / task)
    add_version(store, "v2", tiny_model(task=TASK, seed=2))
    settings = ServiceSettings(
        port=0,
        token=TOKEN,
        checkpoint_dir=tmp_path / "store",
        supporting_set_dir=tmp_path / "support",
        max_body_bytes=2**20,
        torch_threads=1,
    )
    with LocalServer(settings) as running:
        yield running


@pytest.mark.server
@pytest.mark.subprocess
@pytest.mark.timeout(300)
def test_schemathesis_finds_no_server_error_and_no_schema_violation(schema_server, tmp_path):
    command = [
        sys.executable,
        "-m",
        "schemathesis.cli",
        "run",
        schema_server.url + "/openapi.json",
        "--checks",
        ",".join(CHECKS),
        "--max-examples",
        os.environ.get("BIADAPT_SCHEMATHESIS_EXAMPLES", "10"),
        "--seed",
        "13",
        "--header",
        f"Authorization: Bearer {TOKEN}",
        "--request-timeout",
        "60",
        "--no-color",
        "--generation-database",
        "none",
        "--warnings",
        "off",
    ]
    run = subprocess.run(command, capture_output=True, text=True, timeout=280, cwd=tmp_path)
    assert run.returncode == 0, run.stdout[-12000:] + run.stderr[-3000:]
    assert "passed" in run.stdout
