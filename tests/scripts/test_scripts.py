"""Every script kept in scripts/ and results/ still runs against today's code.

Each answers ``--help`` in a subprocess, which imports all it uses; each attribute a
diagnostic monkeypatches still exists, and its replacement still takes the arguments the
code passes to the original (``physics_variants.py`` rotted so: it wrapped a method with the
signature it had before harness 2).  No scene is built.
"""

import ast
import importlib
import inspect
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.subprocess]

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("biadapt", "client", "service", "models", "sim_harness", "experiments")
SCRIPTS = sorted([*REPO.glob("scripts/*.py"), *REPO.glob("results/**/*.py")])
SHELL_SCRIPTS = sorted(REPO.glob("scripts/*.sh"))


def _name(path: Path) -> str:
    return str(path.relative_to(REPO))


def test_the_scripts_are_found():
    assert {"scripts/export_run.py", "results/harness-change/replay_cell.py"} <= {_name(p) for p in SCRIPTS}


@pytest.mark.parametrize("script", SCRIPTS, ids=_name)
def test_script_answers_help(script):
    result = subprocess.run(
        [sys.executable, str(script), "--help"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "usage" in result.stdout.lower()


@pytest.mark.parametrize("script", SHELL_SCRIPTS, ids=_name)
def test_shell_script_parses(script):
    result = subprocess.run(["bash", "-n", str(script)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def _dotted(node: ast.expr) -> list[str] | None:
    if isinstance(node, ast.Name):
        return [node.id]
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None else [*base, node.attr]
    return None


def _positional(args: ast.arguments) -> tuple[int, int, bool]:
    """(positional parameters, required ones, takes *args) of a def or lambda."""
    n = len(args.posonlyargs) + len(args.args)
    return n, n - len(args.defaults), args.vararg is not None


def _patches(tree: ast.Module):
    """(line, dotted target, the arguments of each def or lambda it may be given) of every
    ``a.b = value`` (both branches of ``x if c else y``)."""
    defs = {n.name: n.args for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)}
    for node in ast.walk(tree):
        if not isinstance(node, ast.Assign):
            continue
        for target in node.targets:
            for t in target.elts if isinstance(target, ast.Tuple) else [target]:
                chain = _dotted(t) if isinstance(t, ast.Attribute) else None
                if chain is None:
                    continue
                values = [] if t is not target else [node.value]
                if values and isinstance(node.value, ast.IfExp):
                    values = [node.value.body, node.value.orelse]
                replacements = [
                    v.args if isinstance(v, ast.Lambda) else defs.get(v.id) if isinstance(v, ast.Name) else None
                    for v in values
                ]
                yield node.lineno, chain, [r for r in replacements if r is not None]


@pytest.mark.parametrize("script", SCRIPTS, ids=_name)
def test_monkeypatches_fit_the_code(script):
    tree = ast.parse(script.read_text())
    aliases = {}  # local name -> (module, attributes below it)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            aliases.update({a.asname: (a.name, []) for a in node.names if a.asname})
        elif isinstance(node, ast.ImportFrom) and node.module:
            aliases.update({a.asname or a.name: (node.module, [a.name]) for a in node.names})
    for line, chain, replacements in _patches(tree):
        if chain[0] not in aliases or aliases[chain[0]][0].split(".")[0] not in PACKAGES:
            continue  # an attribute of the script's own objects
        module, below = aliases[chain[0]]
        original = importlib.import_module(module)
        for attr in [*below, *chain[1:]]:
            assert hasattr(original, attr), (
                f"{_name(script)}:{line} patches {'.'.join(chain)}, which {module} no longer has"
            )
            original = getattr(original, attr)
        if not callable(original):
            continue
        params = [
            p
            for p in inspect.signature(original).parameters.values()
            if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
        ]
        required = sum(p.default is p.empty for p in params)
        for n, n_required, star in map(_positional, replacements):
            assert (n >= len(params) or star) and n_required <= required, (
                f"{_name(script)}:{line} replaces {'.'.join(chain)}{inspect.signature(original)} with a function of "
                f"{n} positional parameters ({n_required} required)"
            )
