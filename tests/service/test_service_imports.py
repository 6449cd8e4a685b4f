"""Import boundaries: the thin client pulls neither torch nor fastapi; the server no SAPIEN."""

import subprocess
import sys

import pytest

pytestmark = pytest.mark.subprocess


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys; {statement}; print(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=".")
    return set(out.stdout.split())


def test_client_needs_only_httpx_numpy_pydantic():
    loaded = _loaded_after("import client; from client import BiAdaptClient, AsyncBiAdaptClient")
    assert not loaded & {"torch", "fastapi", "starlette", "sapien", "uvicorn", "models", "service", "open3d"}


def test_server_never_imports_sapien():
    loaded = _loaded_after("from service.app import create_app; from service.settings import ServiceSettings; create_app(ServiceSettings(checkpoint_dir='/tmp/biadapt-import-check'))")
    assert "fastapi" in loaded and "sapien" not in loaded
