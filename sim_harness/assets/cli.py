"""``biadapt assets ...``: list, build and look at the procedural objects."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import track
from rich.table import Table

from .build import CATEGORIES, INSTANCES_PER_CATEGORY, all_instances, build_instance, default_cache_dir
from .splits import SPLIT_NAMES, load_splits


def register_assets(app: typer.Typer) -> None:
    """Add the ``assets`` command group to ``app``."""
    assets = typer.Typer(help="Procedural articulated objects: list, build, render.", no_args_is_help=True)
    app.add_typer(assets, name="assets")
    console = Console()

    @assets.command("list")
    def list_(json_out: bool = typer.Option(False, "--json", help="Print one JSON object last.")) -> None:
        """Categories, instance counts and task splits."""
        splits = load_splits()
        table = Table("task", "split", "instances")
        summary = {}
        for task in splits.tasks:
            summary[task] = {s: len(splits.instances_for(task, s)) for s in SPLIT_NAMES}
            for split, count in summary[task].items():
                table.add_row(task, split, str(count))
        console.print(f"categories: {', '.join(CATEGORIES)} ({INSTANCES_PER_CATEGORY} instances each)")
        console.print(table)
        if json_out:
            print(json.dumps({"categories": list(CATEGORIES), "instances": len(all_instances()), "splits": summary}))

    @assets.command("build")
    def build(
        category: Optional[str] = typer.Option(None, help="Only this category."),
        force: bool = typer.Option(False, help="Rebuild even if cached."),
        cache_dir: Optional[Path] = typer.Option(None, help=f"Cache root (default {default_cache_dir()})."),
    ) -> None:
        """Generate every instance into the cache."""
        if category is not None and category not in CATEGORIES:
            raise typer.BadParameter(f"unknown category {category!r}; expected one of {', '.join(CATEGORIES)}")
        todo = [(c, i) for c, i in all_instances() if category in (None, c)]
        for c, i in track(todo, description="building assets"):
            asset = build_instance(c, i, cache_dir=cache_dir, force=force)
        console.print(f"{len(todo)} instances in {Path(asset.urdf_path).parents[1]}")

    @assets.command("show")
    def show(
        category: str,
        index: int,
        out: Path = typer.Option(Path("out/asset.png"), help="PNG to write."),
        q: float = typer.Option(0.0, help="Joint value (clipped to the limits)."),
        seed: int = typer.Option(0, help="Seed of the camera placement (as in the environment)."),
    ) -> None:
        """Render one instance to a PNG through the environment's own camera."""
        from PIL import Image

        from sim_harness.observe import observe_instance

        try:
            asset = build_instance(category, index)
        except ValueError as err:
            raise typer.BadParameter(str(err)) from None
        q = min(max(q, asset.joint.lower), asset.joint.upper)
        observation = observe_instance(category, index, joint_q=q, seed=seed)
        out.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(observation.rgb).save(out)
        console.print(f"{asset.instance_id} at q={q:g} -> {out}")


def register(app: typer.Typer, bench: typer.Typer) -> None:
    """The package-wide CLI hook (docs/contracts.md); assets has no benchmarks."""
    register_assets(app)
