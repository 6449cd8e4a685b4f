"""A real uvicorn server on a loopback port: in a background thread of this process
(``LocalServer``, for tests and tools) or as a child process (``ServerProcess``)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time

import httpx
import uvicorn

from service.app import create_app
from service.settings import ServiceSettings


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def wait_healthy(url: str, timeout: float, alive) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not alive():
            raise RuntimeError(f"the server on {url} exited during start-up")
        try:
            if httpx.get(url + "/healthz", timeout=1.0).status_code == 200:
                return
        except httpx.TransportError:
            time.sleep(0.05)
    raise TimeoutError(f"the server on {url} did not answer /healthz within {timeout} s")


class ServerProcess:
    """``python -m service`` in a child process on a free loopback port; ``env`` adds
    BIADAPT_* settings."""

    def __init__(self, env: dict[str, str], startup_timeout: float = 60.0):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self._env = {**os.environ, **env, "BIADAPT_HOST": "127.0.0.1", "BIADAPT_PORT": str(self.port)}
        self._proc: subprocess.Popen | None = None
        self._startup_timeout = startup_timeout

    def start(self) -> ServerProcess:
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "service"], env=self._env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        try:
            wait_healthy(self.url, self._startup_timeout, lambda: self._proc.poll() is None)
        except Exception:
            self.stop()
            raise
        return self

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def stop(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()
            self._proc.wait(timeout=10)


class LocalServer:
    """``with LocalServer(settings) as server: BiAdaptClient(server.url, ...)``."""

    def __init__(self, settings: ServiceSettings, startup_timeout: float = 60.0):
        if settings.port == 0:
            settings = settings.model_copy(update={"port": free_port(settings.host)})
        self.settings = settings
        self.app = create_app(settings)
        config = uvicorn.Config(self.app, host=settings.host, port=settings.port, log_level="warning", lifespan="on")
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._server.run, name="biadapt-uvicorn", daemon=True)
        self._startup_timeout = startup_timeout

    @property
    def url(self) -> str:
        return f"http://{self.settings.host}:{self.settings.port}"

    def start(self) -> LocalServer:
        self._thread.start()
        try:
            wait_healthy(self.url, self._startup_timeout, self._thread.is_alive)
        except Exception:
            self.stop()
            raise
        return self

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(timeout=10)

    def __enter__(self) -> LocalServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
