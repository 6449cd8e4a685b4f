"""A local Bi-Adapt server for harness jobs that were given checkpoints but no ``--server``.

It runs ``python -m service`` as a child process on a free loopback port with a private
version store, uploads each checkpoint through the client (so the harness only ever talks
HTTP), and activates it for its task.
"""

from __future__ import annotations

import os
import secrets
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from client import BiAdaptClient, TransportError
from contract.bundle import pack_checkpoint_dir


@contextmanager
def local_server(
    checkpoints: list[Path], supporting_set_dir: Path | None = None, torch_threads: int = 1
) -> Iterator[tuple[str, str]]:
    """Yields (url, token) of a running server with ``checkpoints`` imported and active."""
    token = secrets.token_hex(16)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    url = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory(prefix="biadapt-serve-") as store:
        env = {
            **os.environ,
            "BIADAPT_HOST": "127.0.0.1",
            "BIADAPT_PORT": str(port),
            "BIADAPT_TOKEN": token,
            "BIADAPT_CHECKPOINT_DIR": store,
            "BIADAPT_TORCH_THREADS": str(torch_threads),
        }
        if supporting_set_dir is not None:
            env["BIADAPT_SUPPORTING_SET_DIR"] = str(Path(supporting_set_dir).resolve())
        log = Path(store) / "server.log"
        with open(log, "wb") as log_file:
            process = subprocess.Popen(
                [sys.executable, "-m", "service"], env=env, stdout=log_file, stderr=subprocess.STDOUT
            )
        try:
            with BiAdaptClient(url, token=token, retries=0) as client:
                _wait_healthy(client, process, log)
                for index, checkpoint in enumerate(checkpoints):
                    name = f"local-{index}"
                    client.import_checkpoint(pack_checkpoint_dir(checkpoint), name)
                    client.activate(name)
            yield url, token
        finally:
            process.terminate()
            process.wait(timeout=30)


def _wait_healthy(client: BiAdaptClient, process: subprocess.Popen, log: Path, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"the local server exited during start-up: {log.read_text(errors='replace')[-2000:]}")
        try:
            client.healthz()
            return
        except TransportError:
            time.sleep(0.2)
    raise TimeoutError(f"the local server did not answer within {timeout} s")
