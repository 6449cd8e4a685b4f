"""A local Bi-Adapt server for harness jobs that were given checkpoints but no ``--server``.

It runs ``python -m service`` as a child process on a free loopback port with a private
version store, uploads each checkpoint through the client (so the harness only ever talks
HTTP), and activates it for its task.
"""

from __future__ import annotations

import secrets
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from client import BiAdaptClient
from client.bundle import pack_checkpoint_dir


@contextmanager
def local_server(checkpoints: list[Path], supporting_set_dir: Path | None = None, torch_threads: int = 1) -> Iterator[tuple[str, str]]:
    """Yields (url, token) of a running server with ``checkpoints`` imported and active."""
    from service.local import ServerProcess

    token = secrets.token_hex(16)
    with tempfile.TemporaryDirectory(prefix="biadapt-serve-") as store:
        env = {"BIADAPT_TOKEN": token, "BIADAPT_CHECKPOINT_DIR": store, "BIADAPT_TORCH_THREADS": str(torch_threads)}
        if supporting_set_dir is not None:
            env["BIADAPT_SUPPORTING_SET_DIR"] = str(Path(supporting_set_dir).resolve())
        server = ServerProcess(env).start()
        try:
            with BiAdaptClient(server.url, token=token) as client:
                for index, checkpoint in enumerate(checkpoints):
                    name = f"local-{index}"
                    client.import_checkpoint(pack_checkpoint_dir(checkpoint), name)
                    client.activate(name)
            yield server.url, token
        finally:
            server.stop()
