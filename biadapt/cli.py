"""The ``biadapt`` command line: one program whose subcommands come from each package.

Each package that offers commands has a ``cli.py`` with ``register(app, bench)``; this
module only composes them, so a package missing its extras (e.g. the thin-client install
has no SAPIEN) simply contributes no commands.
"""

from __future__ import annotations

import importlib
import signal
import sys

from biadapt.openmp import prefer_passive_waiting

# Packages that contribute commands, each through ``register(app, bench)``.
COMMAND_MODULES = (
    "sim_harness.cli",
    "experiments.cli",
    "models.cli",
    "models.correspondence.cli",
    "service.cli",
    "benchmarks.cli",
    "robot.cli",
)


def build_app():
    try:
        import typer
    except ImportError:  # the thin-client install has no CLI extras
        sys.exit("biadapt: the command line needs the extras: pip install 'bi-adapt[all]'")

    app = typer.Typer(help="Bi-Adapt: few-shot bimanual manipulation of novel object categories.", no_args_is_help=True)
    bench = typer.Typer(
        help="Benchmarks: each prints figures, and one JSON object last with --json.", no_args_is_help=True
    )
    app.add_typer(bench, name="bench")
    for module_name in COMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as err:
            if err.name and err.name.split(".")[0] in {"torch", "sapien", "fastapi", "uvicorn", "transformers"}:
                continue  # extras for this package are not installed
            raise
        module.register(app, bench)
    return app


def exit_on_sigterm() -> None:
    """``kill`` (SIGTERM) ends a command as Ctrl-C does, through its ``finally`` blocks and
    context managers, so an experiment's server and worker processes stop with it instead
    of living on as orphans (Python's default for SIGTERM skips all cleanup)."""
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))


def main() -> None:
    prefer_passive_waiting()  # before any command imports torch
    exit_on_sigterm()
    app = build_app()
    app()


if __name__ == "__main__":
    main()
