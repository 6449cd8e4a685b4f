"""Import boundaries: the contract pulls neither torch, FastAPI nor httpx; the thin client
no torch or FastAPI; the server no SAPIEN, and never the client (it owns the contract
through ``contract/``, not through its own client)."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.subprocess


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys; {statement}; print(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=".")
    return set(out.stdout.split())


def _imported_packages(package: str) -> set[str]:
    """Top-level packages named by any import statement in ``package``'s source, lazy ones included."""
    found = set()
    for path in (REPO / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return found


def test_contract_needs_only_pydantic_numpy():
    loaded = _loaded_after("import contract.schemas, contract.wire, contract.bundle")
    assert "pydantic" in loaded
    assert not loaded & {"torch", "fastapi", "starlette", "httpx", "sapien", "client", "service", "models"}
    assert _imported_packages("contract") <= {
        "__future__",
        "base64",
        "binascii",
        "biadapt",
        "contract",
        "io",
        "math",
        "numpy",
        "pathlib",
        "pydantic",
        "tarfile",
        "time",
        "typing",
    }


def test_client_needs_only_httpx_numpy_pydantic():
    loaded = _loaded_after("import client; from client import BiAdaptClient, AsyncBiAdaptClient")
    assert not loaded & {
        "torch",
        "fastapi",
        "starlette",
        "sapien",
        "uvicorn",
        "models",
        "service",
        "open3d",
        "matplotlib",
        "robot",
    }


def test_server_imports_the_contract_never_the_client():
    imported = _imported_packages("service")
    assert "contract" in imported
    assert not imported & {"client", "robot", "sapien", "sim_harness", "experiments"}


SERVE_AND_ASK = """
import pathlib, sys, tempfile
sys.path.insert(0, "tests/service")
from service_helpers import TASK, TOKEN, add_version, observation, source_of, tiny_model
from client import BiAdaptClient
from models.correspondence import SupportingSet
from service.local import LocalServer
from service.settings import ServiceSettings
from service.store import VersionStore

root = pathlib.Path(tempfile.mkdtemp())
add_version(VersionStore(root / "store"), "v1", tiny_model(seed=1), activate=True)
SupportingSet(TASK, [source_of(observation("syn-scissors", seed=3, angle=0.0))]).save(root / "support" / TASK)
settings = ServiceSettings(port=0, token=TOKEN, checkpoint_dir=root / "store", supporting_set_dir=root / "support", torch_threads=1)
with LocalServer(settings) as server, BiAdaptClient(server.url, token=TOKEN, timeout=120) as client:
    seen = observation(seed=4).robot_view()
    mapped = client.map_observation(seen, TASK, k=2)
    assert client.propose(seen.points, TASK, mapped.candidates(), n_samples=4, top_k=1).actions
    assert client.checkpoints().active == {TASK: "v1"}
"""


def test_server_never_imports_sapien():
    """A fresh process (the test suite's own has SAPIEN loaded) serves /map and /propose."""
    loaded = _loaded_after(f"exec({SERVE_AND_ASK!r})")
    assert {"fastapi", "uvicorn", "torch", "models", "service"} <= loaded and "sapien" not in loaded
    assert "sim_harness" not in loaded
