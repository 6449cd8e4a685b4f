"""The commands, run through typer on real files: build a set, map with a figure, eval, bench."""

from __future__ import annotations

import json

import numpy as np
import typer
from typer.testing import CliRunner

from models.correspondence.cli import register
from models.correspondence.synthetic import synthetic_observation

from synthetic_dataset import write_dataset


def _app() -> typer.Typer:
    app, bench = typer.Typer(), typer.Typer()
    app.add_typer(bench, name="bench")
    register(app, bench)
    return app


def _last_json(output: str) -> dict:
    return json.loads(output.strip().splitlines()[-1])


def test_build_map_and_show(tmp_path):
    write_dataset(tmp_path / "data")
    runner = CliRunner()
    res = runner.invoke(
        _app(),
        [
            "supporting-set",
            "build",
            "--data",
            str(tmp_path / "data"),
            "--task",
            "unfolding",
            "--out",
            str(tmp_path / "set"),
        ],
    )
    assert res.exit_code == 0, res.output
    assert list((tmp_path / "set" / "features").glob("geometric-*.safetensors"))
    synthetic_observation("syn-scissors", angle=0.7, seed=5).save(tmp_path / "target.npz")
    png = tmp_path / "fig.png"
    res = runner.invoke(
        _app(),
        [
            "map",
            str(tmp_path / "target.npz"),
            "--set",
            str(tmp_path / "set"),
            "--k",
            "3",
            "--nms-radius",
            "0",
            "--show",
            str(png),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    out = _last_json(res.stdout)
    assert out["backbone"] == "geometric@5" and len(out["pairs"]) == 3
    from PIL import Image

    img = np.asarray(Image.open(png))
    assert img.shape[0] > 300 and img.std() > 10  # a real drawing, not a blank canvas


def test_eval_and_bench_print_one_json_object_last(tmp_path, monkeypatch):
    """A backbone without weights here is skipped with the reason, and the others still run."""
    monkeypatch.setenv("BIADAPT_DIFT_PATH", str(tmp_path / "no-weights"))
    runner = CliRunner()
    res = runner.invoke(
        _app(),
        [
            "eval-correspondence",
            "--synthetic",
            "--targets",
            "3",
            "--backbone",
            "geometric",
            "--backbone",
            "dift",
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    out = _last_json(res.stdout)
    assert set(out["families"]["revolute"]) == {"geometric", "random", "normalized-coords"}
    assert (
        "dift" not in out["backbones"]
        and "no-weights" in out["skipped"]["dift"]
        and "does not exist" in out["skipped"]["dift"]
    )
    res = runner.invoke(_app(), ["bench", "map", "--repeats", "2", "--n-sources", "4", "--json"])
    assert res.exit_code == 0, res.output
    out = _last_json(res.stdout)
    assert out["backend"] == "geometric" and out["p50_ms"] > 0 and out["peak_rss_mb"] > 0 and 0 <= out["pck@0.1"] <= 1
