"""``python -m service``: the server alone, without the rest of the ``biadapt`` CLI (the
Docker image uses this, as it ships without the simulation harness)."""

import typer

from service.cli import serve

if __name__ == "__main__":
    typer.run(serve)
