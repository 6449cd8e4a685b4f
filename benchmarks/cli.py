"""``biadapt bench serve``: the service measured from outside, through the client.

It composes the server (a local process), the client and, for the in-process baseline,
the models, so it lives above all three rather than inside the service.
"""

from __future__ import annotations

import json
import secrets
import tempfile
from pathlib import Path

import typer
from rich.console import Console

console = Console(stderr=True)


def register(app: typer.Typer, bench: typer.Typer) -> None:
    bench.command("serve")(bench_serve)


def _fresh_store(root: Path, task: str, seed: int) -> str:
    """A store with one freshly initialised model (default config) active: for benchmarks
    without a trained checkpoint at hand.  Speed does not depend on the weights."""
    import torch

    from models.checkpoint import save_checkpoint
    from models.networks import PerceptionConfig, PerceptionModel
    from service.store import VersionStore

    torch.manual_seed(seed)
    model = PerceptionModel(PerceptionConfig(task=task))
    store = VersionStore(root)
    store.create(
        "bench-init", lambda d: save_checkpoint(model, d, {"note": "random initial weights, for benchmarking"})
    )
    store.set_active(task, "bench-init")
    return "bench-init"


def _server_model(url: str, task: str, token: str | None):
    """The server's active model for ``task`` (through export) and a same-named backbone."""
    from client import BiAdaptClient
    from models.checkpoint import load_checkpoint
    from models.correspondence import get_backbone
    from service.store import VersionStore

    with BiAdaptClient(url, token=token) as client:
        listing = client.checkpoints()
        if task not in listing.active:
            raise typer.BadParameter(f"the server at {url} has no active checkpoint for {task!r}", param_hint="--task")
        bundle = client.export_checkpoint(listing.active[task])
    files = VersionStore.read_bundle(bundle)
    with tempfile.TemporaryDirectory() as d:
        for name, data in files.items():
            (Path(d) / name).write_bytes(data)
        model = load_checkpoint(d)
    return model, get_backbone(listing.backbone.split("@")[0])


def bench_serve(
    url: str | None = typer.Option(None, help="a running server; default: start one on loopback with a fresh model"),
    task: str = typer.Option("unfolding"),
    requests: int = typer.Option(40, min=5, help="requests per endpoint and mode"),
    concurrency: int = typer.Option(4, min=1),
    image_size: int = typer.Option(224, min=32, help="side of the synthetic /map images"),
    threads: int = typer.Option(1, min=1, help="torch threads, in-process and in a local server"),
    seed: int = typer.Option(0),
    during_adapt: bool = typer.Option(
        False,
        "--during-adapt",
        help="instead: /propose p50/p95/p99 idle, then while a fine-tuning job runs (goal: p99 <= 1.5x idle)",
    ),
    adapt_steps: int = typer.Option(
        3000, min=10, help="with --during-adapt: steps of the job (enough to outlast --requests calls)"
    ),
    token: str | None = typer.Option(
        None, envvar="BIADAPT_TOKEN", help="bearer token of --url (export; /adapt with --during-adapt)"
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object last"),
) -> None:
    """Loopback throughput and latency of /propose and /map, and the added cost of HTTP and
    encoding over the same call in-process (target: at most 10% on /propose).  With
    --during-adapt, /propose latency idle and during a fine-tuning job, in one run."""
    import torch

    from benchmarks import serve as bench
    from service.local import ServerProcess

    torch.set_num_threads(threads)
    cfg = bench.BenchConfig(task=task, requests=requests, concurrency=concurrency, image_size=image_size, seed=seed)
    with tempfile.TemporaryDirectory() as tmp:
        server = None
        if url is None:  # a separate process: a server thread here would share this GIL
            _fresh_store(Path(tmp), task, seed)
            token = secrets.token_hex(16)
            server = ServerProcess(
                {"BIADAPT_CHECKPOINT_DIR": tmp, "BIADAPT_TORCH_THREADS": str(threads), "BIADAPT_TOKEN": token}
            ).start()
            url = server.url
        if token is None:
            raise typer.BadParameter(
                "a token is needed to export the model (and to adapt): set BIADAPT_TOKEN", param_hint="--token"
            )
        try:
            with console.status(f"benchmarking {url} ({requests} requests per endpoint and mode)"):
                if during_adapt:
                    report = bench.during_adapt(url, token, cfg, adapt_steps, log=console.print)
                else:
                    model, backbone = _server_model(url, task, token)
                    report = bench.run(url, cfg, model, backbone, log=console.print)
        finally:
            if server is not None:
                server.stop()
    report["local_server"] = server is not None
    if as_json:
        print(json.dumps(report))
    else:
        console.print_json(json.dumps(report))
