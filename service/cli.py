"""``biadapt serve``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.console import Console

console = Console(stderr=True)


def register(app: typer.Typer, bench: typer.Typer) -> None:
    app.command("serve")(serve)


def serve(
    host: str | None = typer.Option(None, help="listen address [BIADAPT_HOST, default 127.0.0.1]"),
    port: int | None = typer.Option(None, help="port [BIADAPT_PORT, default 8000]"),
    checkpoint_dir: Path | None = typer.Option(None, help="version store [BIADAPT_CHECKPOINT_DIR]"),
    backbone: str | None = typer.Option(None, help="correspondence backbone [BIADAPT_BACKBONE]"),
    supporting_set_dir: Path | None = typer.Option(
        None, help="one supporting set per task, <dir>/<task>/ [BIADAPT_SUPPORTING_SET_DIR]"
    ),
    device: str | None = typer.Option(
        None, help="auto | cpu | cuda: where the networks run [BIADAPT_DEVICE, default auto: CUDA when torch sees one]"
    ),
    amp: bool | None = typer.Option(
        None, "--amp/--no-amp", help="bf16 mixed precision in /adapt fine-tuning, CUDA only [BIADAPT_AMP]"
    ),
) -> None:
    """Run the inference service (uvicorn).  Every setting also reads BIADAPT_* variables;
    the token is only read from BIADAPT_TOKEN, so it never shows in a process list."""
    import uvicorn
    from pydantic import ValidationError

    from service.app import create_app
    from service.engine import resolve_device
    from service.settings import ServiceSettings

    given: dict[str, Any] = {
        "host": host,
        "port": port,
        "checkpoint_dir": checkpoint_dir,
        "backbone": backbone,
        "supporting_set_dir": supporting_set_dir,
        "device": device,
        "amp": amp,
    }
    try:
        settings = ServiceSettings(**{k: v for k, v in given.items() if v is not None})
    except ValidationError as err:  # e.g. an empty or short BIADAPT_TOKEN: refuse to start
        for problem in err.errors():
            console.print(f"[red]invalid setting {'.'.join(map(str, problem['loc']))}: {problem['msg']}[/red]")
        raise typer.Exit(2) from None
    try:
        on = resolve_device(settings.device, settings.amp)
    except ValueError as err:  # cuda asked for without one, or amp off CUDA: refuse before binding the port
        console.print(f"[red]{err}[/red]")
        raise typer.Exit(2) from None
    console.print(
        f"serving on http://{settings.host}:{settings.port} (store {settings.checkpoint_dir}, backbone {settings.backbone}, networks on {on})"
    )
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="info")
