"""``biadapt assets ...``: list, build, import (real PartNet-Mobility folders) and look at objects."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import track
from rich.table import Table

from biadapt.tasks import TASK_NAMES

from .build import CATEGORIES, INSTANCES_PER_CATEGORY, all_instances, build_instance, default_cache_dir
from .instances import is_imported, load_instance
from .partnet import import_folders, read_index
from .splits import SPLIT_NAMES, load_splits


def register_assets(app: typer.Typer) -> None:
    """Add the ``assets`` command group to ``app``."""
    assets = typer.Typer(
        help="Articulated objects (procedural, or imported PartNet-Mobility folders): list, build, import, render.",
        no_args_is_help=True,
    )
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
        imported = sorted(read_index())
        console.print(f"categories: {', '.join(CATEGORIES)} ({INSTANCES_PER_CATEGORY} instances each)")
        console.print(
            f"imported: {', '.join(imported) if imported else 'none (biadapt assets import FOLDER --category NAME)'}"
        )
        console.print(table)
        if json_out:
            print(
                json.dumps(
                    {
                        "categories": list(CATEGORIES),
                        "instances": len(all_instances()),
                        "imported": imported,
                        "splits": summary,
                    }
                )
            )

    @assets.command("import")
    def import_(
        paths: list[Path] = typer.Argument(
            ...,
            help="PartNet-Mobility object folders (<Category>/<id>/ with mobility.urdf), or category folders holding them.",
        ),
        category: str = typer.Option(
            ..., help="Category name of the objects (e.g. Box): their ids become partnet:Box/<folder>."
        ),
        task: str | None = typer.Option(
            None,
            help=f"Import for this task ({', '.join(TASK_NAMES)}): it picks the joint and is checked; default: every task the chosen joint fits.",
        ),
        scale: str = typer.Option(
            "auto",
            help="'auto' (largest extent as the harness's objects of the kind, so two Panda hands fit) or a factor.",
        ),
        cache_dir: Path | None = typer.Option(None, help=f"Cache root (default {default_cache_dir()})."),
        json_out: bool = typer.Option(False, "--json", help="Print one JSON object last."),
    ) -> None:
        """Register real object folders in the asset registry (converted once, cached by content); a bad folder is reported and skipped."""
        if task is not None and task not in TASK_NAMES:
            raise typer.BadParameter(
                f"unknown task {task!r}; expected one of {', '.join(TASK_NAMES)}", param_hint="--task"
            )
        if scale != "auto":
            try:
                value = float(scale)
            except ValueError:
                value = -1.0
            if not value > 0:
                raise typer.BadParameter(f"expected 'auto' or a positive number, got {scale!r}", param_hint="--scale")
        if "/" in category or ":" in category or not category:
            raise typer.BadParameter(f"a plain name like Box, got {category!r}", param_hint="--category")
        result = import_folders(paths, category, task, scale if scale == "auto" else float(scale), cache_dir)
        for row in result["imported"]:
            console.print(
                f"{row['id']}: joint {row['task_joint']}, scale x{row['scale']:g}, {row['mass']:g} kg, "
                f"{row['physics_like']}'s joint physics, tasks {', '.join(row['tasks'])}"
            )
            for warning in row["warnings"]:
                console.print(f"  [yellow]warning[/] {escape(warning)}")
        for row in result["errors"]:
            console.print(f"[red]refused[/] {escape(row['path'])}: {escape(row['error'])}")
        console.print(f"{len(result['imported'])} imported, {len(result['errors'])} refused")
        if json_out:
            print(json.dumps(result))

    @assets.command("build")
    def build(
        category: str | None = typer.Option(None, help="Only this category."),
        force: bool = typer.Option(False, help="Rebuild even if cached."),
        cache_dir: Path | None = typer.Option(None, help=f"Cache root (default {default_cache_dir()})."),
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
        category: str = typer.Argument(
            ..., help="A procedural category (with INDEX), or an imported id like partnet:Box/100141."
        ),
        index: int | None = typer.Argument(None, help="Instance index of a procedural category."),
        out: Path = typer.Option(Path("out/asset.png"), help="PNG to write."),
        q: float | None = typer.Option(
            None, help="Joint value (clipped to the limits); default 0, or the task's start with --task."
        ),
        task: str | None = typer.Option(None, help="Place the object as this task starts it."),
        seed: int = typer.Option(0, help="Seed of the camera placement (as in the environment)."),
        grasps: bool = typer.Option(
            False, "--grasps", help="Draw both hands closed at the oracle's grasps (check an import's approach sides)."
        ),
    ) -> None:
        """Render one instance to a PNG through the environment's own camera."""
        from PIL import Image

        from sim_harness.observe import observe_instance

        instance_id = category if is_imported(category) else f"{category}-{index}"
        if index is None and not is_imported(category):
            raise typer.BadParameter(
                "a procedural category needs INDEX (or give an imported id like partnet:Box/100141)"
            )
        if task is not None and task not in TASK_NAMES:
            raise typer.BadParameter(
                f"unknown task {task!r}; expected one of {', '.join(TASK_NAMES)}", param_hint="--task"
            )
        try:
            asset = load_instance(instance_id)
        except ValueError as err:
            raise typer.BadParameter(str(err)) from None
        if q is not None or task is None:
            q = min(max(q or 0.0, asset.joint.lower), asset.joint.upper)
        from sim_harness.env import BimanualEnv

        env = BimanualEnv()
        observation = observe_instance(instance_id, joint_q=q, seed=seed, task=task, env=env)
        out.parent.mkdir(parents=True, exist_ok=True)
        if grasps:
            from sim_harness.heuristic import heuristic_actions

            Image.fromarray(env.grasp_picture(heuristic_actions(env))).save(out)
        else:
            Image.fromarray(observation.rgb).save(out)
        assert observation.meta is not None  # a rendered frame of the harness has its ground truth
        console.print(f"{asset.instance_id} at q={observation.meta['joint_q']:.3g} -> {out}")


def register(app: typer.Typer, bench: typer.Typer) -> None:
    """The package-wide CLI hook (docs/contracts.md); assets has no benchmarks."""
    register_assets(app)
